"""The museum tour guide's foundations (book §6.2, MINERVA): plain classes, no zenoh.

* `travel_times`: the learned model of the time to move between exhibits (an SQLite table of
  examples and per-pair maximum-likelihood estimates, with a distance prior),
* `compose`: composing the rest of a tour on the fly so that it best fits the time left, over
  the exhibit pairs that fit together topic-wise; when to end a tour; the static baseline tours,
* `topics`: exhibits by topic, for tour requests about one topic,
* `validate`: which exhibits the robot cannot reach (the path planner, offline).

The exhibits and their pairs come from the museum's SATD map (`maps/museum.yaml`,
`SatdMap.exhibits` and `SatdMap.tour_pairs`); docs/museum.md describes it all. The SRC's tour
guide uses them (`src_agent.guide`, `src_agent.plans.tour`).
"""
