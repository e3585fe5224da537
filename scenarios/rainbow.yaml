# The rainbow demo (thesis ch. 7): one arm sorts randomly placed pieces along the
# colour strip by spectrum. Positions are in the table frame (m, rad): origin at the
# centre of the 60 × 60 cm working area, x away from the robot, y to its left.
name: rainbow
arms: [left]
realism: realistic
pieces:
  random:
    count: 6
    colors: [red, orange, yellow, green, blue, purple]
    seed: 1
strip:
  y: 0.36
  x_from: -0.21
  x_to: 0.32
  width: 0.07
  colors: [red, orange, yellow, green, blue, purple]
