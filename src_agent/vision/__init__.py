"""Image processing as part of the plans (book §2.3.1, §3.1.4, §3.2.2, §6.4.2).

* `requests`: what the Recipe process modules send — plan parameters (book keywords such as
  ``:CANNY``, ``:SIZE (240 320)``) turned into capture server requests; no middleware.
* the process modules GRAB-IMAGE, PROCESS-IMAGE, RPL-CREATE-ROI, RPL-PROCESS-IMAGE,
  LOAD-/UNLOAD-RECIPE-MODULE, POINT-CAMERA and START-/STOP-WATCHING-OUT-FOR-VISUAL-EVENTS,
  bound to Recipe and the pan-tilt server over the bus, are in `src_agent/binding/vision.py`
  (the binding is the only part of the SRC that touches the bus).
* `plans`: the book's image-processing plans — Fig. 2.13, the IP-EXAMPLE pipeline (Fig. 3.12),
  FIND-A-PREDICTED-LINE with alternative methods, recognizing furniture, checking a letter's
  colour on a desk, watching for a person approaching.
"""
