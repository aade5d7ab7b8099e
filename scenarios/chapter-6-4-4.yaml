# Book §6.4.4: shortly after it starts on a delivery the robot is turned by 70 degrees behind
# the back of its odometry. The localization notices (the position becomes ambiguous or
# inaccurate), the relocalization stabilizer takes the wheels and localizes actively, and the
# interrupted navigation resumes and completes: the letter from nobody's desk (A-117) reaches
# Hanno's desk (A-112). A visitor at nobody's desk hands the letter over.
# A plain 70-degree turn no longer needs the stabilizer: the position tracking searches the
# scan around its last pose and finds the turned robot within a second (sensor resetting; the
# plain turn is tests/integration/test_navigation.py's kidnap). So here the robot, as it enters
# the hallway with the letter, is also carried 3 m west and 1.5 m north, beyond that search:
# the tracking loses it as the book's did, and the relocalization starts from a uniform belief.
name: chapter-6-4-4
speed: 20
clock: "14:00"
seed: 5
robot:
  pose: [24.0, 6.0, 90]
people:
  - {name: visitor, desk: nobody-desk}
items:
  - {id: blue-letter, kind: letter, color: blue, at: nobody-desk}
events:
  - at: 0
    request: {item: blue-letter, to: hanno-desk, from: visitor}
  - when: {robot_in: hallway}
    kidnap: {rotate: 70, move: [-3.0, 1.5]}
end:
  max_time: 1800
  when: idle
