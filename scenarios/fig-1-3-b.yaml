# Book Fig. 1.3 (b): A-120 closes while the robot is in A-111 and opens while it is in A-110.
# The failed delivery of the red letter becomes an opportunity (CLOSED-DOOR-TACTICS), taken
# when the robot passes A-120 on its way to A-113 and sees the door open.
name: fig-1-3-b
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
  - when: {robot_in: A-110}
    door: A-120
    state: open
end:
  max_time: 1800
  when: idle
