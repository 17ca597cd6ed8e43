# shelterbot arena (see docs/maps.md)
name: challenge_2015
description: 'The 2015 course (shared/reference/legacy-maps/challenge_2015.txt), converted: the walls the challenge-2015 arena family keeps.'
bounds: {xmin: -0.6096, ymin: -0.4953, xmax: 3.05, ymax: 4.6419}
start: {x: 0.0, y: 0.0, theta: 0.0}
sites:
- {x: 0.0, y: 2.5}
obstacles:
- - [-0.6096, 0.4191]
  - [0.2032, 0.4191]
  - [0.2032, 0.635]
  - [-0.6096, 0.635]
- - [-0.6096, 0.4191]
  - [0.0254, 1.8923]
  - [-0.6096, 2.1336]
  - [-0.6096, 1.2192]
- - [0.8763, 1.2192]
  - [0.9144, 1.124]
  - [1.4859, 1.3335]
  - [1.4478, 1.4351]
- - [1.0033, 1.8351]
  - [1.4478, 1.4351]
  - [1.4986, 1.4986]
  - [1.0668, 1.9304]
- - [0.7938, 1.251]
  - [0.8763, 1.2192]
  - [1.0033, 1.8351]
  - [0.9271, 1.8415]
- - [0.3048, 3.4417]
  - [0.5143, 3.4417]
  - [0.5143, 4.6419]
  - [0.3048, 4.6419]
- - [1.8192, 3.8481]
  - [3.0384, 3.8481]
  - [3.0384, 4.064]
  - [1.8192, 4.064]
- - [2.0097, 0.762]
  - [2.0097, -0.4953]
  - [2.2383, -0.4953]
  - [2.2383, 0.762]
hidden_walls: []
blocks:
- {x: 0.0, y: 0.0, colour: red, size: 1, theta: 0.0}
- {x: 0.0, y: 1.22, colour: blue, size: 1, theta: 0.0}
- {x: 0.32, y: 2.875, colour: yellow, size: 1, theta: 0.0}
- {x: 1.878, y: 3.464, colour: orange, size: 1, theta: 0.0}
- {x: 2.262, y: -0.304, colour: green, size: 1, theta: 0.0}
- {x: 0.581, y: 2.343, colour: red, size: 1, theta: 0.0}
- {x: 2.3, y: 2.595, colour: blue, size: 2, theta: 0.0}
- {x: -0.232, y: 3.494, colour: yellow, size: 1, theta: 0.0}
fiducials:
- {x: -0.6125, y: 4.1375, top_colour: green, bottom_colour: blue, top_radius: 0.055, bottom_radius: 0.055}
- {x: 0.5, y: 4.125, top_colour: blue, bottom_colour: yellow, top_radius: 0.055, bottom_radius: 0.055}
- {x: 3.0125, y: 3.325, top_colour: green, bottom_colour: orange, top_radius: 0.055, bottom_radius: 0.055}
- {x: 1.9875, y: -0.475, top_colour: red, bottom_colour: green, top_radius: 0.055, bottom_radius: 0.055}
- {x: -0.5125, y: 0.65, top_colour: yellow, bottom_colour: red, top_radius: 0.055, bottom_radius: 0.055}
- {x: 1.45, y: 1.425, top_colour: blue, bottom_colour: red, top_radius: 0.055, bottom_radius: 0.055}
- {x: 0.8625, y: 1.225, top_colour: orange, bottom_colour: blue, top_radius: 0.055, bottom_radius: 0.055}
wall_height: 0.5
