# SATD map of a museum for the tour guide (book §6.2, MINERVA; docs/museum.md). Units: metres and
# degrees. Same format as a-wing.yaml: the "hallway" is one large exhibition hall (40 x 16.6 m),
# the two galleries north of it are its "rooms", each behind a 2 m doorway whose door stands open.
# The walls are derived from the room table by maps/satd.py.
name: museum
bounds: [0.0, 0.0, 40.0, 25.0]          # x0, y0, x1, y1
outer_wall: 0.2
room_wall: 0.15
doorway_width: 2.0                      # wide museum doorways
door_open_deg: 60
door_closed_deg: 10
hallway:
  name: exhibition-hall
  interior_y: [0.2, 16.8]
  south_wall_y: [0.0, 0.2]              # no rooms on the south side: the hall's south wall is the outer wall
  north_wall_y: [16.8, 17.0]
rooms:
  - {name: west-gallery, side: north, x: [0.0, 20.0],  door_x: 10.0, role: gallery, p_open: 1.0}
  - {name: east-gallery, side: north, x: [20.0, 40.0], door_x: 30.0, role: gallery, p_open: 1.0}
# Furniture. pose: [x, y, front heading]; size: [width along the front, depth, height].
# Pillars carry the roof: full height, every sensor sees them. Rope barriers keep visitors (and the
# robot) away from the big machines; satd.py makes a barrier only its rope, z 0.80..0.95 (ROPE_BAND):
# the lasers (0.25 m) look under it, the sonars (0.85 m) hear it, the planners know it from the map.
furniture:
  - {name: pillar-1, category: pillar, room: exhibition-hall, pose: [12.0, 5.5, 0],  size: [0.5, 0.5, 3.0]}
  - {name: pillar-2, category: pillar, room: exhibition-hall, pose: [20.0, 5.5, 0],  size: [0.5, 0.5, 3.0]}
  - {name: pillar-3, category: pillar, room: exhibition-hall, pose: [28.0, 5.5, 0],  size: [0.5, 0.5, 3.0]}
  - {name: pillar-4, category: pillar, room: exhibition-hall, pose: [12.0, 11.5, 0], size: [0.5, 0.5, 3.0]}
  - {name: pillar-5, category: pillar, room: exhibition-hall, pose: [20.0, 11.5, 0], size: [0.5, 0.5, 3.0]}
  - {name: pillar-6, category: pillar, room: exhibition-hall, pose: [28.0, 11.5, 0], size: [0.5, 0.5, 3.0]}
  - {name: rope-steam-engines, category: barrier, room: exhibition-hall, pose: [4.7, 2.75, 90],  size: [7.8, 0.05, 0.95]}
  - {name: rope-corliss,       category: barrier, room: exhibition-hall, pose: [3.2, 8.5, 0],    size: [3.0, 0.05, 0.95]}
  - {name: rope-locomotive,    category: barrier, room: exhibition-hall, pose: [34.5, 2.95, 90], size: [6.6, 0.05, 0.95]}
  - {name: rope-telegraphs,    category: barrier, room: west-gallery,    pose: [4.2, 22.95, -90], size: [7.0, 0.05, 0.95]}
  - {name: rope-eniac,         category: barrier, room: east-gallery,    pose: [27.0, 23.1, -90], size: [4.4, 0.05, 0.95]}
approach_distance: 0.6
places:
  - {name: charger, pose: [39.2, 12.5, 180], role: charger}
  - {name: central-area, pose: [20.0, 8.5, 0], role: central-area}   # where tours start and end
  - {name: entrance, pose: [20.0, 0.9, 90], role: entrance}   # visitors come in and go out here (world/visitors.py)
people: []
mail_domain: museum.local
robot_mail: minerva@museum.local
robot_start: {room: exhibition-hall, pose: [38.2, 12.5, 180]}
# Exhibits (book §6.2): pose [x, y] is the centre of the plinth the exhibit stands on, an obstacle box
# of size [along x, along y, height] (default 0.8 x 0.8 x 1.2); presentation [x, y, heading] is
# where the robot presents it from, facing it; talk_s the length of the oral presentation (s).
# Topics: steam-engines and transport in the hall's west and east, electricity along its south wall,
# communication in the west gallery, computing in the east gallery.
exhibits:
  - {name: newcomen-engine, topic: steam-engines, pose: [2.5, 1.4], size: [1.6, 1.2, 2.5], presentation: [2.5, 3.6, -90], talk_s: 75}
  - {name: watt-engine, topic: steam-engines, pose: [6.5, 1.4], size: [1.6, 1.2, 2.5], presentation: [6.5, 3.6, -90], talk_s: 90}
  - {name: corliss-engine, topic: steam-engines, pose: [1.6, 8.5], size: [1.6, 2.0, 2.5], presentation: [4.0, 8.5, 180], talk_s: 60}
  - {name: steam-turbine, topic: steam-engines, pose: [2.0, 14.5], size: [1.2, 1.2, 1.5], presentation: [3.8, 14.5, 180], talk_s: 45}
  - {name: steam-fire-pump, topic: steam-engines, pose: [6.0, 15.8], size: [1.2, 1.0, 1.5], presentation: [6.0, 14.2, 90], talk_s: 40}
  - {name: voltaic-pile, topic: electricity, pose: [14.5, 1.0], presentation: [14.5, 2.5, -90], talk_s: 35}
  - {name: faraday-disk, topic: electricity, pose: [18.0, 1.0], presentation: [18.0, 2.5, -90], talk_s: 50}
  - {name: edison-dynamo, topic: electricity, pose: [22.0, 1.2], size: [1.4, 1.2, 1.6], presentation: [22.0, 2.9, -90], talk_s: 70}
  - {name: light-bulbs, topic: electricity, pose: [25.5, 1.0], presentation: [25.5, 2.5, -90], talk_s: 55}
  - {name: tesla-motor, topic: electricity, pose: [16.0, 16.0], presentation: [16.0, 14.6, 90], talk_s: 60}
  - {name: john-bull-locomotive, topic: transport, pose: [34.5, 1.5], size: [5.0, 1.4, 2.5], presentation: [34.5, 3.8, -90], talk_s: 90}
  - {name: model-t, topic: transport, pose: [38.2, 8.5], size: [2.6, 1.8, 1.5], presentation: [35.8, 8.5, 0], talk_s: 65}
  - {name: bicycle, topic: transport, pose: [33.5, 16.0], presentation: [33.5, 14.6, 90], talk_s: 30}
  - {name: wright-engine, topic: transport, pose: [37.0, 16.0], size: [1.0, 0.8, 1.2], presentation: [37.0, 14.6, 90], talk_s: 55}
  - {name: morse-telegraph, topic: communication, pose: [2.0, 24.1], presentation: [2.0, 22.3, 90], talk_s: 60}
  - {name: bell-telephone, topic: communication, pose: [5.5, 24.1], presentation: [5.5, 22.3, 90], talk_s: 50}
  - {name: phonograph, topic: communication, pose: [14.0, 24.1], presentation: [14.0, 22.7, 90], talk_s: 45}
  - {name: marconi-radio, topic: communication, pose: [18.0, 24.1], presentation: [18.0, 22.7, 90], talk_s: 55}
  - {name: television, topic: communication, pose: [10.0, 21.8], size: [1.0, 0.8, 1.4], presentation: [10.0, 20.3, 90], talk_s: 40}
  - {name: hollerith-tabulator, topic: computing, pose: [23.0, 24.1], size: [1.2, 0.8, 1.4], presentation: [23.0, 22.7, 90], talk_s: 65}
  - {name: eniac-panel, topic: computing, pose: [27.0, 24.4], size: [3.6, 0.6, 2.5], presentation: [27.0, 22.4, 90], talk_s: 80}
  - {name: transistor, topic: computing, pose: [33.5, 24.1], presentation: [33.5, 22.7, 90], talk_s: 35}
  - {name: apple-ii, topic: computing, pose: [37.0, 21.0], size: [1.0, 0.8, 1.0], presentation: [35.5, 21.0, 0], talk_s: 50}
# 77 unordered pairs that fit together topic-wise (book §6.2.2, L2669): every pair of the same topic
# (3 topics x 10 + 2 x 6 = 42), and 35 across topics that tell one story.
tour_pairs:
  # steam-engines (10)
  - [newcomen-engine, watt-engine]
  - [newcomen-engine, corliss-engine]
  - [newcomen-engine, steam-turbine]
  - [newcomen-engine, steam-fire-pump]
  - [watt-engine, corliss-engine]
  - [watt-engine, steam-turbine]
  - [watt-engine, steam-fire-pump]
  - [corliss-engine, steam-turbine]
  - [corliss-engine, steam-fire-pump]
  - [steam-turbine, steam-fire-pump]
  # electricity (10)
  - [voltaic-pile, faraday-disk]
  - [voltaic-pile, edison-dynamo]
  - [voltaic-pile, light-bulbs]
  - [voltaic-pile, tesla-motor]
  - [faraday-disk, edison-dynamo]
  - [faraday-disk, light-bulbs]
  - [faraday-disk, tesla-motor]
  - [edison-dynamo, light-bulbs]
  - [edison-dynamo, tesla-motor]
  - [light-bulbs, tesla-motor]
  # transport (6)
  - [john-bull-locomotive, model-t]
  - [john-bull-locomotive, bicycle]
  - [john-bull-locomotive, wright-engine]
  - [model-t, bicycle]
  - [model-t, wright-engine]
  - [bicycle, wright-engine]
  # communication (10)
  - [morse-telegraph, bell-telephone]
  - [morse-telegraph, phonograph]
  - [morse-telegraph, marconi-radio]
  - [morse-telegraph, television]
  - [bell-telephone, phonograph]
  - [bell-telephone, marconi-radio]
  - [bell-telephone, television]
  - [phonograph, marconi-radio]
  - [phonograph, television]
  - [marconi-radio, television]
  # computing (6)
  - [hollerith-tabulator, eniac-panel]
  - [hollerith-tabulator, transistor]
  - [hollerith-tabulator, apple-ii]
  - [eniac-panel, transistor]
  - [eniac-panel, apple-ii]
  - [transistor, apple-ii]
  # across: steam-engines / transport (engines that moved things) (7)
  - [watt-engine, john-bull-locomotive]
  - [corliss-engine, john-bull-locomotive]
  - [newcomen-engine, john-bull-locomotive]
  - [steam-fire-pump, john-bull-locomotive]
  - [steam-fire-pump, model-t]
  - [steam-turbine, wright-engine]
  - [watt-engine, model-t]
  # across: steam-engines / electricity (steam drives the dynamos) (6)
  - [steam-turbine, edison-dynamo]
  - [corliss-engine, edison-dynamo]
  - [steam-turbine, tesla-motor]
  - [watt-engine, faraday-disk]
  - [corliss-engine, light-bulbs]
  - [steam-turbine, light-bulbs]
  # across: electricity / communication (current carries messages) (7)
  - [voltaic-pile, morse-telegraph]
  - [faraday-disk, morse-telegraph]
  - [edison-dynamo, phonograph]
  - [light-bulbs, phonograph]
  - [tesla-motor, marconi-radio]
  - [voltaic-pile, bell-telephone]
  - [light-bulbs, television]
  # across: communication / computing (signals become data) (6)
  - [morse-telegraph, hollerith-tabulator]
  - [marconi-radio, transistor]
  - [television, transistor]
  - [bell-telephone, transistor]
  - [television, apple-ii]
  - [phonograph, apple-ii]
  # across: electricity / computing (tubes, relays, semiconductors) (4)
  - [edison-dynamo, eniac-panel]
  - [light-bulbs, eniac-panel]
  - [tesla-motor, hollerith-tabulator]
  - [voltaic-pile, transistor]
  # across: transport / electricity, communication, computing (5)
  - [model-t, edison-dynamo]
  - [model-t, tesla-motor]
  - [wright-engine, marconi-radio]
  - [model-t, hollerith-tabulator]
  - [wright-engine, eniac-panel]
