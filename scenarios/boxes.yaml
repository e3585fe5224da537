# The boxes demo: one arm puts each piece into the box of its colour.
name: boxes
arms: [right]
realism: realistic
pieces:
  random:
    count: 6
    colors: [red, yellow, green, blue]
    seed: 2
boxes:
  - {color: red,    x: -0.18, y: -0.40}
  - {color: yellow, x: -0.06, y: -0.40}
  - {color: green,  x:  0.06, y: -0.40}
  - {color: blue,   x:  0.18, y: -0.40}
