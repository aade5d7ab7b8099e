# Book Fig. 1.3 (b) by mail: the jobs of fig-1-3-a-mail; A-120 closes while the robot is in
# A-111 and opens while it is in A-110. The failed delivery of the red letter becomes an
# opportunity (CLOSED-DOOR-TACTICS), taken when the robot passes A-120 on its way to A-113;
# Wolfram gets the acknowledgements and the completion mails.
name: fig-1-3-b-mail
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
    mail: {from: wolfram, subject: Delivery,
           body: "Could you please put the red letter on the meeting table in room A-111 on Michael's desk in room A-120."}
  - at: 1
    mail: {from: wolfram, subject: Another delivery,
           body: "Please deliver the green book from the librarian's desk to Jan's desk."}
  - when: {robot_in: A-111}
    door: A-120
    state: closed
  - when: {robot_in: A-110}
    door: A-120
    state: open
end:
  max_time: 1800
  when: idle
