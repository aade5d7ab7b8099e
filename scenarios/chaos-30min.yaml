# Chaos soak (issue 7): 30 minutes of sim time in which `rhino chaos --rate 3` kills a random
# module about every 20 sim s (tests/integration/test_faults.py runs both). Eight deliveries
# arrive over the first twenty minutes, all doors open; every one must be delivered exactly
# once although colli, localization, the planner, the servers and the SRC itself keep dying.
name: chaos-30min
speed: 10
clock: "09:00"
seed: 3
robot:
  pose: [24.0, 6.0, 90]
items:
  - {id: red-letter, kind: letter, color: red, at: meeting-table}
  - {id: green-book, kind: book, color: green, at: librarian-desk}
  - {id: blue-book, kind: book, color: blue, at: wolfram-desk}
  - {id: yellow-letter, kind: letter, color: yellow, at: oleg-desk}
  - {id: blue-letter, kind: letter, color: blue, at: dieter-desk}
  - {id: red-book, kind: book, color: red, at: hanno-desk}
  - {id: green-letter, kind: letter, color: green, at: jan-desk}
  - {id: yellow-book, kind: book, color: yellow, at: michael-desk}
events:
  - {at: 0, request: {item: red-letter, to: michael-desk, from: wolfram}}
  - {at: 0, request: {item: green-book, to: jan-desk, from: wolfram}}
  - {at: 240, request: {item: blue-book, to: hanno-desk, from: wolfram}}
  - {at: 420, request: {item: yellow-letter, to: librarian-desk, from: oleg}}
  - {at: 600, request: {item: blue-letter, to: wolfram-desk, from: dieter}}
  - {at: 780, request: {item: red-book, to: oleg-desk, from: hanno}}
  - {at: 960, request: {item: green-letter, to: meeting-table, from: jan}}
  - {at: 1140, request: {item: yellow-book, to: dieter-desk, from: michael}}
end:
  max_time: 1800
  when: time
