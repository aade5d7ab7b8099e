# Book chapter 5 in the courier: the robot stands at Wolfram's desk in A-111 and takes the blue
# book lying there to Jan's desk in A-113 — the task of the second learning session
# (`rhino learn nav --from wolfram-desk --to jan-desk`). With a learned plan in the plan library
# (data/nav-plans.json, or `rhino run --plans FILE`) ROBOT-GOTO runs the SRNP: the trace's
# nav-start names it and `subplan` events show its subplans activating; `--no-learned` runs the
# default plan.
name: chapter-5-learned
speed: 20
clock: "12:00"
seed: 3
robot:
  pose: [10.1, 19.8, 180]
items:
  - {id: blue-book, kind: book, color: blue, at: wolfram-desk}
events:
  - at: 0
    request: {item: blue-book, to: jan-desk, from: wolfram}
end:
  max_time: 900
  when: idle
