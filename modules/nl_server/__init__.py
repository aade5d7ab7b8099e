"""nl_server: mail → KQML speech act → parsed content → resolved against the SATD map, and
pseudo-English generation for the robot's replies (book §3.1.2, §6.4.1).

The SRC uses `interpreter.Interpreter` (or the server's `srv/interpret`), `generator.Generator`
(or `srv/generate`) and `examples()` for people whose mail it could not understand.
"""

from modules.nl_server.examples import examples

__all__ = ["examples"]
