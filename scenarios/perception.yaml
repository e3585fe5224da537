# The perception benchmark's cell: eight pieces and three decoy markers (printed labels
# with ids no piece uses) on the table, seen through the realistic cameras (noise,
# exposure drift, glare, mount and encoder errors).
name: perception
arms: [left, right]
realism: realistic
pieces:
  random:
    count: 8
    colors: [red, orange, yellow, green, blue, purple]
    seed: 2
decoys:
  - {x: -0.10, y:  0.12, marker: 77, yaw: 0.4}
  - {x:  0.12, y: -0.05, marker: 88}
  - {x:  0.02, y: -0.22, marker: 95, yaw: -0.8}
