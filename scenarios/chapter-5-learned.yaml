# Book chapter 5 in the courier: the robot stands at the desk in A-117 and takes the blue folder
# lying there to Michael's desk in A-120 — the task of the first learning session
# (`rhino learn nav --from nobody-desk --to michael-desk`). With a learned plan in the plan
# library (data/nav-plans.json, or `rhino run --plans FILE`) ROBOT-GOTO runs the SRNP: the
# trace's nav-start names it and `subplan` events show its subplans activating; `--no-learned`
# runs the default plan.
name: chapter-5-learned
speed: 20
clock: "12:00"
seed: 3
robot:
  pose: [24.55, 3.0, 0]
items:
  - {id: blue-book, kind: book, color: blue, at: nobody-desk}
events:
  - at: 0
    request: {item: blue-book, to: michael-desk, from: wolfram}
end:
  max_time: 900
  when: idle
