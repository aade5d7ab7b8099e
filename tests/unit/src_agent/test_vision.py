"""The SRC's image-processing plans without processes: their RPL text (Fig. 2.13, Fig. 3.12),
their control semantics on the virtual clock against simulated process modules (the models the
projector uses), revision of a pipeline, and the request builders of the Recipe process modules."""

from __future__ import annotations

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from src_agent.plans.loading import load_item
from src_agent.rpl import (
    Fluent,
    Interpreter,
    Match,
    Node,
    RevisionRule,
    SimulatedProcessModule,
    TaskStatus,
    find_named,
    format_plan,
    get_at,
)
from src_agent.vision.plans import fig_2_13, ip_example, look_for_predicted_line
from src_agent.vision.requests import (
    create_roi_request,
    grab_request,
    module_request,
    process_request,
    watch_request,
)

FIG_3_12 = """\
(named-subplan IP-EXAMPLE
  (with-local-fluents
    ((create-roi-done-fl false)
     (create-roi-roi-fl false)
     (process-image-done-fl false)
     (process-image-image-fl false)
     (process-image-roi-fl false))
    (drive img-out process-image-image-fl
      (plan
        (named-subplan CREATE-ROI
          (seq
            (pm-call RPL-CREATE-ROI
              :image (fluent-value img-in)
              :borders ((100 10) (240 240))
              :roi-out create-roi-roi-fl
              :done create-roi-done-fl)
            (wait-for create-roi-done-fl)))
        (named-subplan PROCESS-IMAGE
          (seq
            (pm-call RPL-PROCESS-IMAGE
              :image (fluent-value img-in)
              :roi (fluent-value create-roi-roi-fl)
              :operator :CANNY
              :threshold 80
              :image-out process-image-image-fl
              :roi-out process-image-roi-fl
              :done process-image-done-fl)
            (wait-for process-image-done-fl)))
        (:order CREATE-ROI PROCESS-IMAGE)))))"""


def test_ip_example_expands_as_in_fig_3_12():
    assert format_plan(ip_example()) == FIG_3_12


def test_fig_2_13_grabs_into_locally_created_fluents():
    text = format_plan(fig_2_13())
    assert text.startswith("(with-local-fluents\n  ((img-id-fl false) (done-fl false))")
    assert ":size (240 320)" in text and ":grabbed-image img-id-fl" in text and ":done done-fl" in text
    assert text.rstrip(")").endswith("(wait-for done-fl")


def test_a_pipeline_is_revised_like_any_plan():
    """A revision rule swaps the edge detector of IP-EXAMPLE; the plan runs with the new one."""

    def applicable(plan):
        path = find_named(plan, "PROCESS-IMAGE")
        return Match(path, get_at(plan, path), {}) if path is not None else None

    def transform(plan, match):
        body = match.node.children[0]  # (seq (pm-call RPL-PROCESS-IMAGE ...) (wait-for ...))
        call = body.children[0]
        sobel = Node(
            call.kind,
            call.args,
            call.children,
            [(k, ":SOBEL" if k == "operator" else v) for k, v in call.kwargs if k != "threshold"],
        )
        return match.node.with_child(0, body.with_child(0, sobel))

    revised = RevisionRule("USE-SOBEL", applicable, transform).apply(ip_example())
    assert ":operator :SOBEL" in format_plan(revised) and ":CANNY" not in format_plan(revised)
    ip = Interpreter()
    ip.fluent("img-in", 7)
    out = ip.fluent("img-out", None)
    ip.register_process_module(
        SimulatedProcessModule("RPL-CREATE-ROI", 0.1, effect=lambda a: a.params["roi-out"].set(3))
    )
    seen = SimulatedProcessModule(
        "RPL-PROCESS-IMAGE",
        0.2,
        effect=lambda a: a.params["image-out"].set((a.params["operator"], a.params["roi"])),
    )
    ip.register_process_module(seen)
    assert ip.run_until_complete(revised).status is TaskStatus.SUCCEEDED
    assert out.value == (":SOBEL", 3)


class LineWorld:
    """Simulated Recipe for FIND-A-PREDICTED-LINE: each detector reports its confidence after its time."""

    def __init__(self, ip: Interpreter, confidence: dict[str, tuple[float, float]]):
        self.holders: list[tuple] = []
        for name, effect in (
            ("GRAB-IMAGE", lambda a: a.params["grabbed-image"].set(11)),
            ("PROCESS-IMAGE", lambda a: a.params["line-out"].set([10.0, 20.0, 12.0, 200.0])),
            ("RPL-CREATE-ROI", lambda a: a.params["roi-out"].set(5)),
        ):
            ip.register_process_module(SimulatedProcessModule(name, 0.1, effect=effect))
        ip.register_process_module(SimulatedProcessModule("LOAD-RECIPE-MODULE", 0.01))

        def match(a):
            self.holders.append((ip.valves["WHEELS"].holder.value, ip.valves["CAMERA"].holder.value))
            a.params["confidence-out"].set(confidence[a.params["method"]][1])

        ip.register_process_module(
            SimulatedProcessModule(
                "RPL-PROCESS-IMAGE", lambda p, rng: confidence[p["method"]][0], effect=match
            )
        )


def test_the_first_confident_detector_ends_the_look():
    ip = Interpreter()
    world = LineWorld(ip, {":HOUGH": (1.0, 0.4), ":LSD": (2.0, 0.9)})
    for n in ("ROBOT-X", "ROBOT-Y", "ROBOT-O"):
        ip.fluent(n, 0.0)
    task = ip.run_until_complete(look_for_predicted_line("wolfram-shelf"))
    assert task.status is TaskStatus.SUCCEEDED
    assert 2.0 < ip.now < 2.5  # LSD was confident at 2.2 s; no waiting for the time bound
    assert all(w is not None and c is not None for w, c in world.holders)  # under WHEELS and CAMERA


def test_no_confident_detector_fails_at_the_time_bound():
    ip = Interpreter()
    LineWorld(ip, {":HOUGH": (1.0, 0.4), ":LSD": (2.0, 0.6)})
    for n in ("ROBOT-X", "ROBOT-Y", "ROBOT-O"):
        ip.fluent(n, 0.0)
    task = ip.run_until_complete(look_for_predicted_line("wolfram-shelf", time_bound=5.0))
    assert task.status is TaskStatus.FAILED and task.failure.keyword == ":predicted-line-not-found"
    assert ip.now == pytest.approx(5.22, abs=0.05)
    assert ip.valves["WHEELS"].holder.value is None


def _loading(ip: Interpreter, verdict: str | None):
    for n in ("ROBOT-X", "ROBOT-Y", "ROBOT-O"):
        ip.fluent(n, 0.0)
    ip.fluent("PRESSED-BUTTON", None)
    speech = SimulatedProcessModule("EXECUTE-SPEECH-ACT", 1.0)
    ip.register_process_module(speech)
    ip.register_process_module(
        SimulatedProcessModule("WAIT-BUTTON", 5.0, effect=lambda a: ip.fluents["PRESSED-BUTTON"].set("red"))
    )
    ip.register_primitive("UPDATE-CONTAINER", lambda ctx, rid, colour: None)
    for name in ("HANDOVER-BEGIN", "HANDOVER-END"):
        ip.register_primitive(name, lambda ctx, rid, act: None)
    checks: list[dict] = []
    ip.register_primitive(
        "EVENT", lambda ctx, kind, **data: checks.append(data) if kind == "letter-check" else None
    )
    if verdict is not None:
        for name, effect in (
            ("GRAB-IMAGE", lambda a: a.params["grabbed-image"].set(4)),
            ("PROCESS-IMAGE", lambda a: a.params["verdict-out"].set(verdict)),
        ):
            ip.register_process_module(SimulatedProcessModule(name, 0.2, effect=effect))
        for name in ("LOAD-RECIPE-MODULE", "POINT-CAMERA"):
            ip.register_process_module(SimulatedProcessModule(name, 0.05))
    return speech, checks


@pytest.mark.parametrize(
    "verdict, loaded", [("expected", True), ("none", True), (None, True), ("other", False)]
)
def test_loading_looks_at_the_letter_first(verdict, loaded):
    """`other` (twice): letters on the desk, none of the colour asked for — nobody is asked to load one.
    `none` (nothing seen) and no camera at all (no vision modules): the button press decides."""
    ip = Interpreter()
    speech, checks = _loading(ip, verdict)
    task = ip.run_until_complete(load_item("r1", "red-letter", "the red letter", "red", "michael-desk"))
    assert (task.status is TaskStatus.SUCCEEDED) == loaded, task.failure
    assert len(speech.events("activate")) == (1 if loaded else 0)
    looks = 2 if verdict == "other" else 1  # a verdict `other` is checked by a second look
    assert (
        checks == [{"request": "r1", "desk": "michael-desk", "colour": "red", "verdict": verdict}] * looks
    )  # in the trace
    if not loaded:
        assert task.failure.keyword == ":wrong-letter-colour" and task.failure.data["desk"] == "michael-desk"


def test_items_other_than_letters_are_not_looked_at():
    ip = Interpreter()
    _loading(ip, "other")
    task = ip.run_until_complete(load_item("r1", "green-book", "the green book"))
    assert task.status is TaskStatus.SUCCEEDED
    assert "CHECK-LETTER-COLOUR" not in format_plan(task.node)


# ------------------------------------------------------------------ request builders
def test_requests_speak_recipes_names():
    done, out = Fluent("done", False), Fluent("img", False)
    assert grab_request({"camera": ":PANTILT", "size": (240, 320), "colour": True, "done": done}) == {
        "camera": "pantilt",
        "height": 240,
        "width": 320,
        "colour": True,
    }
    assert process_request(
        {
            "image": 3,
            "roi": 9,
            "operator": ":MATCH-LINES",
            "method": ":LSD",
            "min-length": 20,
            "predicted": (1, 2, 3, 4),
            "image-out": out,
            "done": done,
        }
    ) == {
        "operator": "match_lines",
        "roi": 9,
        "params": {"method": "lsd", "min_length": 20, "predicted": [1, 2, 3, 4]},
    }
    assert create_roi_request({"image": 3, "borders": ((100, 10), (240, 240))})["params"] == {
        "rect": [100.0, 10.0, 140.0, 230.0]
    }
    assert create_roi_request({"image": 3, "line": (10, 20, 12, 200), "margin": 5})["params"] == {
        "rect": [5.0, 15.0, 12.0, 190.0]
    }
    assert watch_request({"class": ":IMAGE-REGION-WITH-MOTION", "period": 0.2}) == {
        "action": "start",
        "class": "image-region-with-motion",
        "period": 0.2,
    }
    assert module_request({"name": ":EDGES"}) == {"module": "edges"}


def test_an_image_not_grabbed_yet_is_a_clear_error():
    with pytest.raises(ValueError, match="not an index"):
        process_request({"image": False, "operator": ":CANNY"})


values = (
    st.none()
    | st.booleans()
    | st.integers(-5, 500)
    | st.floats(allow_nan=True)
    | st.text(max_size=8)
    | st.lists(st.integers(-5, 500) | st.floats() | st.text(max_size=3), max_size=5)
)
params = st.dictionaries(
    st.sampled_from(
        [
            "image",
            "roi",
            "operator",
            "size",
            "colour",
            "camera",
            "borders",
            "line",
            "margin",
            "images",
            "class",
            "name",
            "method",
        ]
    ),
    values | st.lists(values, max_size=3),
    max_size=6,
)


@settings(max_examples=200, deadline=None)
@given(p=params)
def test_bad_plan_parameters_are_value_errors(p):
    """The process modules turn ValueError into :bad-parameters; nothing else may escape."""
    for build in (grab_request, process_request, create_roi_request, watch_request, module_request):
        try:
            build(p)
        except ValueError:
            pass
