# SATD map of the A-wing (spec: shared/A-WING.md). Units: metres and degrees.
# The walls are derived from the room table by maps/satd.py; the world, the map server and the
# planners all build their geometry from this one file.
name: a-wing
bounds: [0.0, 0.0, 30.0, 21.0]          # x0, y0, x1, y1
outer_wall: 0.2
room_wall: 0.15
doorway_width: 1.0
door_open_deg: 60                       # open when angle > 60, closed when < 10, else ajar
door_closed_deg: 10
hallway:
  name: hallway
  interior_y: [8.17, 13.10]
  south_wall_y: [7.97, 8.17]
  north_wall_y: [13.10, 13.30]
rooms:
  - {name: A-122, side: south, x: [0.00, 4.30],  door_x: 2.2,  role: office, p_open: 0.9}
  - {name: A-121, side: south, x: [4.30, 8.60],  door_x: 6.4,  role: office, p_open: 0.9}
  - {name: A-120, side: south, x: [8.60, 12.65], door_x: 10.6, role: office, p_open: 0.5, occupants: [michael, dieter]}
  - {name: A-119, side: south, x: [12.65, 16.70], door_x: 14.7, role: office, p_open: 0.9, occupants: [oleg]}
  - {name: A-118, side: south, x: [16.70, 20.75], door_x: 18.7, role: office, p_open: 0.9}
  - {name: A-117, side: south, x: [20.75, 26.00], door_x: 24.0, role: office, p_open: 0.9}
  - {name: A-116, side: south, x: [26.00, 30.00], door_x: 28.0, role: classroom, p_open: 0.9}
  - {name: A-110, side: north, x: [0.00, 8.60],  door_x: 7.5,  role: library, p_open: 0.8, occupants: [librarian]}
  - {name: A-111, side: north, x: [8.60, 12.65], door_x: 10.6, role: meeting-room, p_open: 0.9, occupants: [wolfram]}
  - {name: A-112, side: north, x: [12.65, 16.70], door_x: 14.7, role: office, p_open: 0.9, occupants: [hanno]}
  - {name: A-113, side: north, x: [16.70, 20.75], door_x: 18.7, role: office, p_open: 0.3, occupants: [jan]}
  - {name: A-114, side: north, x: [20.75, 26.00], door_x: 23.4, role: office, p_open: 0.9}
  - {name: A-115, side: north, x: [26.00, 30.00], door_x: 28.0, role: office, p_open: 0.9}
# Furniture. pose: [x, y, front heading]: the heading points from the centre to the side a
# person (and the robot) approaches from. size: [width along the front, depth, height].
# Tables and desks stand at table height: the low lasers see only their legs.
furniture:
  - {name: michael-desk,   category: desk,  room: A-120, owner: michael,  pose: [9.20, 3.50, 0],    size: [1.6, 0.9, 0.75], attributes: {colour: grey, size: big}}
  - {name: dieter-desk,    category: desk,  room: A-120, owner: dieter,   pose: [12.10, 2.00, 180], size: [1.4, 0.7, 0.75], attributes: {colour: brown}}
  - {name: meeting-table,  category: table, room: A-111,                  pose: [10.20, 17.60, -90], size: [1.8, 1.0, 0.75]}
  - {name: wolfram-desk,   category: desk,  room: A-111, owner: wolfram,  pose: [9.15, 19.80, 0],   size: [1.4, 0.7, 0.75]}
  - {name: wolfram-shelf,  category: shelf, room: A-111, owner: wolfram,  pose: [12.33, 17.00, 180], size: [2.0, 0.4, 2.0], attributes: {height: tall, edges: long-vertical}}
  - {name: librarian-desk, category: desk,  room: A-110, owner: librarian, pose: [5.50, 16.60, -90], size: [1.6, 0.8, 0.75]}
  - {name: library-shelf-1, category: shelf, room: A-110,                 pose: [0.45, 17.20, 0],   size: [3.0, 0.4, 2.0]}
  - {name: library-shelf-2, category: shelf, room: A-110,                 pose: [3.20, 20.55, -90], size: [3.0, 0.4, 2.0]}
  - {name: hanno-desk,     category: desk,  room: A-112, owner: hanno,    pose: [13.20, 17.00, 0],  size: [1.4, 0.7, 0.75]}
  - {name: jan-desk,       category: desk,  room: A-113, owner: jan,      pose: [17.20, 17.00, 0],  size: [1.4, 0.7, 0.75]}
  - {name: nobody-desk,    category: desk,  room: A-117,                  pose: [25.50, 3.00, 180], size: [1.4, 0.7, 0.75]}
  - {name: oleg-desk,      category: desk,  room: A-119, owner: oleg,     pose: [13.20, 3.50, 0],   size: [1.4, 0.7, 0.75]}
  - {name: wastebasket-A-120, category: wastebasket, room: A-120,         pose: [12.25, 6.20, 180],   size: [0.3, 0.3, 0.4], movable: true}
  - {name: wastebasket-A-111, category: wastebasket, room: A-111,         pose: [12.25, 14.00, 180],  size: [0.3, 0.3, 0.4], movable: true}
approach_distance: 0.6
places:
  - {name: parking, pose: [28.5, 10.6, 180], role: charger}
  - {name: hallway-west, pose: [3.0, 10.6, 0]}
  - {name: hallway-east, pose: [27.0, 10.6, 180]}
people:
  - {name: michael,   desk: michael-desk}
  - {name: dieter,    desk: dieter-desk}
  - {name: wolfram,   desk: wolfram-desk}
  - {name: librarian, desk: librarian-desk}
  - {name: hanno,     desk: hanno-desk}
  - {name: jan,       desk: jan-desk}
  - {name: oleg,      desk: oleg-desk}
mail_domain: a-wing.local
robot_mail: rhino@a-wing.local
robot_start: {room: A-117, pose: [24.0, 6.0, 90]}
