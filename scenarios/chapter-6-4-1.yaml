# Book §6.4.1, communication by mail. Wolfram asks for "the yellow book on the desk in room
# A-120" — A-120 has two desks, so the robot mails a QUERY listing both readings (Michael's desk,
# Dieter's desk) and waits; Wolfram's reply picks Michael's; the robot acknowledges ("I will
# deliver ...") and fetches the book. Then the librarian mails "I will be out of the library for
# 45 minutes" (and closes the library's door): the robot answers "OK. You will be back at ...",
# sees that the book cannot reach the library's desk before 12:30, and mails Wolfram the
# failure naming when the librarian is back.
name: chapter-6-4-1
speed: 20
clock: "12:00"
seed: 1
robot:
  pose: [24.0, 6.0, 90]
people:
  - name: librarian
    away: [["12:02", "12:55"]]
items:
  - {id: yellow-book, kind: book, color: yellow, at: michael-desk}
events:
  - at: 0
    mail: {from: wolfram, subject: Library book,
           body: "Could you please deliver the yellow book on the desk in room A-120 to the desk in the library before 12:30."}
  - when: {event: query}
    mail: {from: wolfram, reply: true,
           body: "Deliver the yellow book on Michael's desk in room A-120 to the desk in the library before 12:30."}
  - when: {event: pickup}
    mail: {from: librarian, subject: Absence, body: "I will be out of the library for 45 minutes."}
  - when: {event: pickup}
    door: A-110
    state: closed
end:
  max_time: 1800
  when: idle
