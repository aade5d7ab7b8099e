# Book §6.2 (MINERVA): a visitor mails the tour guide for a six-minute tour about steam engines
# in the quiet hour before noon, with a few visitors in the hall (one in ten drawn to the robot;
# the same tour at noon among 12-20 visitors: docs/museum.md, "A crowd around a presenting
# robot"). The guide composes the tour on the fly from its travel times (learned ones when the
# table under RHINO_DATA_DIR has them, the prior otherwise), presents each exhibit, revises the
# rest of the tour after each presentation to fit the budget, and returns to the central area.
# `rhino run scenarios/museum-tour.yaml --json` reports the tour under "tours".
name: museum-tour
map: museum
speed: 20
clock: "10:30"
seed: 4
robot:
  pose: [38.2, 12.5, 180]               # 1 m in front of the charger, facing the hall
visitors:
  attracted: 0.1
  schedule: [["10:00", 4], ["12:00", 12], ["15:00", 8]]
events:
  - at: 5
    mail: {from: ada@museum.local, subject: Tour, body: "Please give us a tour about steam engines, 6 minutes."}
  # (without mail: `tour: {topic: steam-engines, budget_s: 360}` asks through srv/tour)
end:
  max_time: 1200
  when: idle
