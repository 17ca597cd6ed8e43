name: broken
bounds: {xmin: 0, ymin: 0, xmax: 4.6, ymax: 3.0}
blocks:
  - {x: 1.0, y: 1.0, colour: purple}
obstacles:
  - [[0, 0], [1, 1]]
