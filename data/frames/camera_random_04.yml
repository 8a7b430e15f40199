%YAML:1.0
---
camera_matrix: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   data: [ 1.4511539761540821e+03, 0., 9.6678283278333618e+02, 0.,
       1.4519158081262997e+03, 5.3553920403565928e+02, 0., 0., 1. ]
distortion_coefficients: !!opencv-matrix
   rows: 1
   cols: 5
   dt: d
   data: [ 0., 0., 0., 0., 0. ]
image_width: 1920
image_height: 1080
