%YAML:1.0
---
camera_matrix: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   data: [ 1.4527000000000000e+03, 0., 9.6379999999999995e+02, 0.,
       1.4493000000000000e+03, 5.4420000000000005e+02, 0., 0., 1. ]
distortion_coefficients: !!opencv-matrix
   rows: 1
   cols: 5
   dt: d
   data: [ -1.1500000000000000e-01, 6.2000000000000000e-02,
       6.9999999999999999e-04, -4.0000000000000002e-04,
       -1.0999999999999999e-02 ]
image_width: 1920
image_height: 1080
