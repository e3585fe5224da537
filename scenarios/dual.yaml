# The dual-arm demo: both arms work in turn; each puts pieces into the boxes on its
# own side, handing over at the middle of the table when a piece lies on the wrong side.
name: dual
arms: [left, right]
realism: realistic
pieces:
  random:
    count: 8
    colors: [red, yellow, green, blue]
    seed: 3
boxes:
  - {color: red,    x: -0.08, y: 0.40}
  - {color: yellow, x:  0.06, y: 0.40}
  - {color: green,  x: -0.08, y: -0.40}
  - {color: blue,   x:  0.06, y: -0.40}
