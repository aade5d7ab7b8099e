# Book Fig. 1.3 (a) by mail: Wolfram mails the two jobs through the SMTP stub; the robot reads
# them (email_server, nl_server), acknowledges each ("I will deliver ..."), delivers the red
# letter from the meeting table in A-111 to Michael's desk in A-120 and the green book from the
# librarian's desk in A-110 to Jan's desk in A-113 (all doors open), and mails when each is done.
name: fig-1-3-a-mail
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
end:
  max_time: 1800
  when: idle
