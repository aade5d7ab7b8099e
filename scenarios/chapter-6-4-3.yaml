# Book §6.4.3, finding things. Hanno mails the book's search request: "Could you find my red
# letter? It is probably in A-120, next to Michael's desk, or in A-111. I need it in 10
# minutes." The robot turns the hints into a prior over the desk and table tops (Fig. 6.12),
# orders the places to look at (Michael's desk first) and sets off — but A-120's door is
# closed. On meeting it the robot plans the search anew without A-120 (Fig. 6.15): the meeting
# table, then Wolfram's desk in A-111. The letter lies on Wolfram's desk (the robot is never
# told so: it sees it with the camera, Recipe's letter-colour operator); Wolfram loads it and
# the robot brings it to Hanno's desk and mails him that it is done.
name: chapter-6-4-3
speed: 20
clock: "12:00"
seed: 1
robot:
  pose: [24.0, 6.0, 90]
doors:
  A-120: closed
items:
  - {id: red-letter, kind: letter, color: red, at: wolfram-desk}
events:
  - at: 0
    mail: {from: hanno, subject: My red letter,
           body: "Could you find my red letter? It is probably in A-120, next to Michael's desk, or in A-111. I need it in 10 minutes."}
end:
  max_time: 1200
  when: idle
