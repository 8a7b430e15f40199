%YAML:1.0
---
camera_matrix: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   data: [ 1.4792402995060097e+03, 0., 9.5919807497993497e+02, 0.,
       1.4827956245484268e+03, 5.4662629495627050e+02, 0., 0., 1. ]
distortion_coefficients: !!opencv-matrix
   rows: 1
   cols: 5
   dt: d
   data: [ 0., 0., 0., 0., 0. ]
image_width: 1920
image_height: 1080
