# Book Fig. 1.3 (c): A-120 closes while the robot is in A-111 and stays closed. The green book
# is delivered; the red letter ends failed with the reason, and the robot parks.
name: fig-1-3-c
speed: 20
clock: "12:00"
seed: 1
robot:
  pose: [24.0, 6.0, 90]
items:
  - {id: red-letter, kind: letter, color: red, at: meeting-table}
  - {id: green-book, kind: book, color: green, at: librarian-desk}
events:
  - at: 0
    request: {item: red-letter, to: michael-desk, from: wolfram}
  - at: 0
    request: {item: green-book, to: jan-desk, from: wolfram}
  - when: {robot_in: A-111}
    door: A-120
    state: closed
end:
  max_time: 1800
  when: idle
