"""The book's vision tasks as plain functions over camera frames (no processes, no bus).

* `furniture.recognize_furniture` — is a known piece of furniture where the pose estimate puts
  it, and how is the pose off (§6.4.2, Fig. 6.11; FIND-A-PREDICTED-LINE).
* `letter.check_letter_colour` — the colour of the letter at a known place on a desk;
  `letter.letters_on_desk` — the colours of the letters lying anywhere on a desk top (what the
  courier checks before loading one).
* `motion.watch_for_motion` / `motion.MotionWatcher` — image-region-with-motion events.

The `recognition` operator module (`tasks/recognition.py`, loaded by processing servers like the
operators of `modules/recipe/operators`) exposes them to processing servers (with the predicted
edges of a piece of furniture, for FIND-A-PREDICTED-LINE).
"""
