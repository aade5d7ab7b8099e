# Book Fig. 1.3 (a): two deliveries, all doors open. The robot takes the red letter from the
# meeting table in A-111 to Michael's desk in A-120, then the green book from the librarian's
# desk in A-110 to Jan's desk in A-113.
name: fig-1-3-a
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
end:
  max_time: 1800
  when: idle
