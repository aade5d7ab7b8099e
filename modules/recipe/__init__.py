"""Recipe: Reconfigurable, Extensible, Capture and Image Processing Environment (book §2.3.1).

Two kinds of process:

* the capture server (`modules.recipe.capture`, module `recipe`): a lightweight, robust process
  that grabs and stores images (in shared memory, `store`), keeps the image and ROI tables
  (`tables`) and all configuration, and is the watchdog of the processing servers
  (`watchdog`, `dispatch`): it starts them, restarts one that crashes or hangs and reconfigures
  it by re-sending LOAD-RECIPE-MODULE for the operator modules it had loaded;
* image processing servers (`modules.recipe.processing`, modules `recipe_ip1`, ...): they load
  and unload operator modules (`operators/`) on command, queue control messages in a control
  scheduler (`scheduler`, `protocol`) and run them on frames mapped from shared memory.

The book's vision tasks are plain functions in `tasks/`.
"""
