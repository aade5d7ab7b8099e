# Book §6.2 (MINERVA): the museum at noon, visitors walking from exhibit to exhibit and a share of
# them drawn to the robot (docs/museum.md, "Visitors"). The robot stands at its start pose next to
# the charger. No tour jobs yet: the courier SRC has nothing to do (and no parking place on this
# map), so the run just lets the crowd come in at noon and ends after five minutes.
name: museum-visitors
map: museum
speed: 20
clock: "11:58"
seed: 3
robot:
  pose: [38.2, 12.5, 180]               # 1 m in front of the charger, facing the hall
visitors:
  seed_offset: 0
  attracted: 0.3                        # share of the visitors drawn to the robot
  schedule: [["10:00", 6], ["12:00", 15], ["15:00", 8]]
end:
  max_time: 300
  when: time
