"""`rhino console`: the operator console (Textual) of a running system or of a recording.

The pieces, so that all but the screen itself can be tested without a terminal or a bus:

* `model`   — what the console knows, fed message by message (`ConsoleModel.take`); plain.
* `panes`   — the text of the panes (modules, fluents, requests, events, plan outlines); plain.
* `mapview` — the A-wing drawn into a grid of any size from the map server's description; plain.
* `live`    — the bus feeding the model: subscriptions, latched values, the SRC asked every 2 s.
* `replay`  — a recording (MCAP) read into a timeline the model is moved along.
* `actions` — what the operator can do: the CLI's own commands (kill, world door, request,
  mail send), a restart through supervisord and the world's pause service.
* `app`     — the Textual screen: widgets, key bindings, confirmations, the redraw clock.
"""
