# DS3-like scene: the head moved to a table in the lab (the same room, see lab.yaml), with many
# objects 0.4-1.5 m away (boxes on the table, a monitor, a lamp, a side board, a hanging sign), so
# near and far points move very differently during a saccade (parallax).
# The PTU base stands at (2.0, 1.2, -0.3) in the lab's world frame (0.8 m above the floor, 0.15 m
# above the table top), turned 15 deg to the left. Conventions as in lab.yaml.
name: lab_near
seed: 3007
texels_per_m: 600
include: [lab.yaml]
head:
  position_m: [2.0, 1.2, -0.3]
  rotation_deg: {yaw: 15.0}

surfaces:
  - {name: near_table, type: box, position_m: [2.65, 1.2, -0.47], size_m: [1.2, 1.8, 0.04],
     texture: {type: noise, min_scale_m: 0.002, max_scale_m: 0.15, std: 35, brightness: 10}}
  - {name: magazine, type: rectangle, position_m: [2.4, 1.25, -0.4495], rotation_deg: {yaw: 10, pitch: 90}, size_m: [0.3, 0.21],
     texture: {type: photo, image: cell}}
  - {name: box_a, type: box, position_m: [2.55, 1.05, -0.36], rotation_deg: {yaw: -12}, size_m: [0.22, 0.3, 0.18],
     texture: {type: clutter, min_size_m: 0.004, max_size_m: 0.06, shapes_per_m2: 2500}}
  - {name: box_b, type: box, position_m: [2.78, 1.55, -0.3], rotation_deg: {yaw: 20}, size_m: [0.2, 0.2, 0.3],
     texture: {type: collage, min_size_m: 0.01, max_size_m: 0.08, patches_per_m2: 900}, faces: {front: {type: photo, image: coins}}}
  - {name: books, type: box, position_m: [2.45, 1.5, -0.42], rotation_deg: {yaw: -10}, size_m: [0.25, 0.18, 0.06],
     texture: {type: checker, square_m: 0.01}, faces: {top: {type: photo, image: text}}}
  - {name: mug, type: box, position_m: [2.4, 0.85, -0.395], rotation_deg: {yaw: 30}, size_m: [0.09, 0.09, 0.11],
     texture: {type: noise, min_scale_m: 0.002, max_scale_m: 0.03, std: 55}}
  - {name: near_monitor, type: box, position_m: [3.05, 1.1, -0.05], rotation_deg: {yaw: 8}, size_m: [0.04, 0.6, 0.38],
     texture: {type: noise, std: 15, brightness: -70}, faces: {front: {type: photo, image: retina}}}
  - {name: monitor_stand, type: box, position_m: [3.06, 1.1, -0.34], rotation_deg: {yaw: 8}, size_m: [0.15, 0.2, 0.2],
     texture: {type: noise, min_scale_m: 0.003, max_scale_m: 0.05, std: 30, brightness: -50}}
  - {name: lamp, type: box, position_m: [2.6, 1.95, -0.15], rotation_deg: {yaw: 40}, size_m: [0.12, 0.12, 0.6],
     texture: {type: clutter, min_size_m: 0.004, max_size_m: 0.04, shapes_per_m2: 3000}}
  - {name: side_board, type: rectangle, position_m: [2.0, 2.35, 0.0], rotation_deg: {yaw: 90}, size_m: [1.2, 1.0],
     texture: {type: collage, min_size_m: 0.02, max_size_m: 0.2, patches_per_m2: 120}}
  - {name: floor_box, type: box, position_m: [2.15, 0.3, -0.8], rotation_deg: {yaw: 12}, size_m: [0.5, 0.5, 0.6],
     texture: {type: clutter, min_size_m: 0.006, max_size_m: 0.1, shapes_per_m2: 900, brightness: 15}}
  - {name: table_crate, type: box, position_m: [2.45, 0.5, -0.33], rotation_deg: {yaw: -20}, size_m: [0.3, 0.25, 0.24],
     texture: {type: collage, min_size_m: 0.01, max_size_m: 0.08, patches_per_m2: 900}}
  - {name: hanging_sign, type: rectangle, position_m: [2.9, 1.3, 0.45], rotation_deg: {yaw: 15, pitch: -20}, size_m: [0.8, 0.45],
     texture: {type: collage, min_size_m: 0.01, max_size_m: 0.12, patches_per_m2: 300}}
  - {name: shelf_left, type: box, position_m: [2.3, 2.2, 0.55], size_m: [0.8, 0.25, 0.03], texture: {type: noise, std: 30},
     faces: {front: {type: noise, std: 30}}}
  - {name: shelf_box, type: box, position_m: [2.2, 2.15, 0.68], rotation_deg: {yaw: 5}, size_m: [0.25, 0.2, 0.22],
     texture: {type: clutter, min_size_m: 0.005, max_size_m: 0.06, shapes_per_m2: 1500}}
