# A cluttered cell for planning: posts among the pieces, and a low wall in front of
# each row of boxes, so a straight move often hits something and the planner has to
# go round or over (the planning benchmark's workcell).
name: cluttered
arms: [left, right]
realism: realistic
pieces:
  random:
    count: 8
    colors: [red, yellow, green, blue]
    seed: 5
boxes:
  - {color: red,    x: -0.08, y: 0.40}
  - {color: yellow, x:  0.06, y: 0.40}
  - {color: green,  x: -0.08, y: -0.40}
  - {color: blue,   x:  0.06, y: -0.40}
obstacles:
  - {x: -0.05, y:  0.14, size: [0.04, 0.04, 0.30]}
  - {x: -0.05, y: -0.14, size: [0.04, 0.04, 0.30]}
  - {x:  0.12, y:  0.00, size: [0.04, 0.04, 0.30]}
  - {x: -0.01, y:  0.32, size: [0.26, 0.02, 0.16]}
  - {x: -0.01, y: -0.32, size: [0.26, 0.02, 0.16]}
