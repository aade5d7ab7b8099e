# Book §6.1.4: a book from Wolfram's desk (A-111) to Jan's desk (A-113), a letter from nobody's
# desk (A-117) to the library; A-113 closes while the robot picks up the book in A-111 and opens
# while it picks up the letter of the third request (from Oleg's desk in A-119 to Michael's desk
# in A-120), which arrives during the tour. The failed delivery of the book waits as an
# opportunity and is taken when the robot passes A-113 again. A visitor sits at nobody's desk
# to hand over the letter.
name: chapter-6-1-4
speed: 20
clock: "10:00"
seed: 2
robot:
  pose: [24.0, 6.0, 90]
people:
  - {name: visitor, desk: nobody-desk}
items:
  - {id: blue-book, kind: book, color: blue, at: wolfram-desk}
  - {id: yellow-letter, kind: letter, color: yellow, at: nobody-desk}
  - {id: red-letter, kind: letter, color: red, at: oleg-desk}
doors:
  A-113: open
events:
  - at: 0
    request: {item: blue-book, to: jan-desk, from: wolfram}
  - at: 0
    request: {item: yellow-letter, to: librarian-desk, from: hanno}
  - when: {robot_in: A-111}
    door: A-113
    state: closed
  - at: 240
    request: {item: red-letter, to: michael-desk, from: oleg}
  - when: {robot_in: A-119}
    door: A-113
    state: open
end:
  max_time: 2400
  when: idle
