%YAML:1.0
---
image_width: 64
image_height: 48
K1: !!opencv-matrix
   rows: 100000
   cols: 100000
   dt: d
   data: [ 1., 0., 0. ]
