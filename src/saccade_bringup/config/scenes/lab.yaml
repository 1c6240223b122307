# A furnished lab room seen by the head at the world origin (DS1/DS2-like: most surfaces 2-5 m
# away). World frame: x forward (pan 0), y left, z up, metres; the floor is 1.10 m below the PTU base.
# Walls/floor/ceiling enclose the head, so every pan-tilt direction sees texture.
# Orientation: rotation_deg {yaw, pitch, roll}; rectangles canonically face -x (a wall ahead);
# yaw 90: a wall on the left facing the origin; pitch 90: floor; pitch -90: ceiling.
name: lab
seed: 2007
texels_per_m: 300
head:
  position_m: [0.0, 0.0, 0.0]
  rotation_deg: {yaw: 0.0}

surfaces:
  # --- room shell: x in [-2.6, 4.2], y in [-3.4, 3.0], z in [-1.1, 1.6] ---
  - {name: front_wall, type: rectangle, position_m: [4.2, -0.2, 0.25], size_m: [6.4, 2.7], texture: {type: clutter, contrast: 0.4, brightness: 25}}
  - {name: back_wall, type: rectangle, position_m: [-2.6, -0.2, 0.25], rotation_deg: {yaw: 180}, size_m: [6.4, 2.7], texture: {type: collage, patches_per_m2: 14, contrast: 0.45, brightness: 20}}
  - {name: left_wall, type: rectangle, position_m: [0.8, 3.0, 0.25], rotation_deg: {yaw: 90}, size_m: [6.8, 2.7], texture: {type: collage, patches_per_m2: 18, contrast: 0.45, brightness: 20}}
  - {name: right_wall, type: rectangle, position_m: [0.8, -3.4, 0.25], rotation_deg: {yaw: -90}, size_m: [6.8, 2.7], texture: {type: clutter, shapes_per_m2: 90, contrast: 0.4, brightness: 25}}
  - {name: floor, type: rectangle, position_m: [0.8, -0.2, -1.1], rotation_deg: {pitch: 90}, size_m: [6.4, 6.8],
     texture: {type: clutter, min_size_m: 0.01, max_size_m: 0.25, shapes_per_m2: 80, contrast: 0.45, brightness: -15}}
  - {name: ceiling, type: rectangle, position_m: [0.8, -0.2, 1.6], rotation_deg: {pitch: -90}, size_m: [6.4, 6.8],
     texture: {type: noise, min_scale_m: 0.01, max_scale_m: 0.4, std: 18, brightness: 60}}

  # --- posters and boards (1-2 cm in front of the walls) ---
  - {name: poster_astronaut, type: rectangle, position_m: [4.19, 0.8, 0.5], size_m: [0.9, 0.9], texture: {type: photo, image: astronaut}}
  - {name: poster_rocket, type: rectangle, position_m: [4.19, -1.2, 0.65], size_m: [1.2, 0.8], texture: {type: photo, image: rocket}}
  - {name: poster_coffee, type: rectangle, position_m: [4.19, -0.3, -0.15], size_m: [0.75, 0.5], texture: {type: photo, image: coffee}}
  - {name: whiteboard, type: rectangle, position_m: [4.18, 2.0, 0.3], size_m: [1.5, 1.0], texture: {type: collage, min_size_m: 0.03, max_size_m: 0.3, patches_per_m2: 40, brightness: 40}}
  - {name: window, type: rectangle, position_m: [0.2, 2.99, 0.55], rotation_deg: {yaw: 90}, size_m: [1.3, 1.0], texture: {type: photo, image: grass, brightness: 50}}
  - {name: poster_chelsea, type: rectangle, position_m: [1.6, 2.99, 0.7], rotation_deg: {yaw: 90}, size_m: [0.6, 0.4], texture: {type: photo, image: chelsea}}
  - {name: poster_hubble, type: rectangle, position_m: [-1.2, 2.99, 0.4], rotation_deg: {yaw: 90}, size_m: [1.0, 0.87], texture: {type: photo, image: hubble_deep_field}}
  - {name: poster_cells, type: rectangle, position_m: [2.2, -3.39, 0.55], rotation_deg: {yaw: -90}, size_m: [0.8, 0.8], texture: {type: photo, image: immunohistochemistry}}
  - {name: poster_camera, type: rectangle, position_m: [0.0, -3.39, 0.45], rotation_deg: {yaw: -90}, size_m: [0.7, 0.7], texture: {type: photo, image: camera}}
  - {name: door, type: rectangle, position_m: [-1.5, -3.39, -0.075], rotation_deg: {yaw: -90}, size_m: [0.9, 2.05],
     texture: {type: noise, min_scale_m: 0.004, max_scale_m: 0.2, std: 30, brightness: -30}}
  - {name: poster_moon, type: rectangle, position_m: [-2.59, 0.5, 0.5], rotation_deg: {yaw: 180}, size_m: [0.8, 0.8], texture: {type: photo, image: moon}}
  - {name: notice_board, type: rectangle, position_m: [-2.59, -1.5, 0.3], rotation_deg: {yaw: 180}, size_m: [1.2, 0.9], texture: {type: photo, image: page}}
  - {name: clock, type: rectangle, position_m: [-2.59, 1.8, 0.95], rotation_deg: {yaw: 180}, size_m: [0.4, 0.3], texture: {type: photo, image: clock}}
  - {name: lamp_1, type: rectangle, position_m: [1.5, 0.0, 1.59], rotation_deg: {pitch: -90}, size_m: [0.3, 1.2], texture: {type: uniform, level: 235}}
  - {name: lamp_2, type: rectangle, position_m: [1.5, -2.0, 1.59], rotation_deg: {pitch: -90}, size_m: [0.3, 1.2], texture: {type: uniform, level: 235}}
  - {name: lamp_3, type: rectangle, position_m: [-0.8, 0.5, 1.59], rotation_deg: {pitch: -90}, size_m: [0.3, 1.2], texture: {type: uniform, level: 235}}

  # --- furniture ---
  - {name: bookshelf, type: box, position_m: [2.6, 2.82, -0.15], size_m: [1.4, 0.35, 1.9],
     texture: {type: collage, min_size_m: 0.03, max_size_m: 0.35, patches_per_m2: 45}}
  - {name: desk, type: box, position_m: [3.7, -1.4, -0.725], size_m: [0.8, 1.6, 0.75], texture: {type: noise, min_scale_m: 0.005, max_scale_m: 0.3, std: 35, brightness: -20}}
  - {name: monitor, type: box, position_m: [3.85, -1.5, -0.1], size_m: [0.05, 0.55, 0.35], texture: {type: noise, std: 20, brightness: -80},
     faces: {front: {type: photo, image: horse, contrast: 0.9}}}
  - {name: desk_box, type: box, position_m: [3.6, -0.85, -0.22], rotation_deg: {yaw: 25}, size_m: [0.3, 0.4, 0.25], texture: {type: clutter, shapes_per_m2: 400, min_size_m: 0.01, max_size_m: 0.1}}
  - {name: cabinet, type: box, position_m: [1.2, -3.15, -0.5], size_m: [1.2, 0.5, 1.2], texture: {type: clutter, shapes_per_m2: 150}}
  - {name: pillar, type: box, position_m: [2.8, -2.3, 0.25], rotation_deg: {yaw: 10}, size_m: [0.3, 0.3, 2.7], texture: {type: clutter, shapes_per_m2: 250, min_size_m: 0.01, max_size_m: 0.12}}
  - {name: table_top, type: box, position_m: [1.3, 1.7, -0.375], rotation_deg: {yaw: -8}, size_m: [0.9, 1.2, 0.05], texture: {type: noise, min_scale_m: 0.005, max_scale_m: 0.2, std: 30}}
  - {name: table_box_a, type: box, position_m: [1.25, 1.45, -0.25], rotation_deg: {yaw: 15}, size_m: [0.3, 0.25, 0.2], texture: {type: clutter, shapes_per_m2: 500, min_size_m: 0.008, max_size_m: 0.08}}
  - {name: table_box_b, type: box, position_m: [1.1, 2.0, -0.2], rotation_deg: {yaw: -30}, size_m: [0.25, 0.25, 0.3],
     texture: {type: collage, min_size_m: 0.02, max_size_m: 0.12, patches_per_m2: 300}, faces: {front: {type: photo, image: cat}}}
  - {name: crate_low, type: box, position_m: [-1.5, 2.2, -0.9], size_m: [0.5, 0.5, 0.4], texture: {type: clutter, shapes_per_m2: 200, min_size_m: 0.01, max_size_m: 0.15, brightness: 20}}
  - {name: crate_high, type: box, position_m: [-1.45, 2.15, -0.55], rotation_deg: {yaw: 20}, size_m: [0.4, 0.4, 0.3], texture: {type: checker, square_m: 0.04}}
  - {name: bin, type: box, position_m: [0.3, -1.6, -0.9], rotation_deg: {yaw: 35}, size_m: [0.35, 0.35, 0.4], texture: {type: noise, min_scale_m: 0.005, max_scale_m: 0.1, std: 50}}
