# Book §6.1.5, prediction-based plan management: a letter in a yellow envelope from Wolfram's
# desk (A-111) to nobody's desk (A-117), and a letter whose envelope colour nobody said from
# Jan's desk (A-113) to Michael's desk (A-120). A-113 is closed at first and opens while the
# robot is in A-111. The letter in A-113 is yellow too: a controller that loads it as an
# opportunity on its way back with the first yellow letter on board carries two letters it
# cannot tell apart. Prediction-based schedule debugging (PPSD) projects the plan in the
# scenarios of its belief state (the unknown colour, the closed door opening), finds the
# probable flaw and separates the two letters: the second is loaded only after the first is
# delivered. A visitor at nobody's desk takes the first letter.
name: chapter-6-1-5
speed: 20
clock: "11:00"
seed: 3
robot:
  pose: [24.0, 6.0, 90]
people:
  - {name: visitor, desk: nobody-desk}
items:
  - {id: yellow-letter, kind: letter, color: yellow, at: wolfram-desk}
  - {id: letter-a113, kind: letter, color: yellow, at: jan-desk}
doors:
  A-113: closed
events:
  - at: 0
    request: {item: yellow-letter, to: nobody-desk, from: wolfram}
  - at: 0
    request: {item: letter-a113, to: michael-desk, from: jan}
  - when: {robot_in: A-111}
    door: A-113
    state: open
end:
  max_time: 2400
  when: idle
