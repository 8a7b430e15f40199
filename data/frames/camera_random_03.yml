%YAML:1.0
---
camera_matrix: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   data: [ 1.4733090121115142e+03, 0., 9.6126128439517652e+02, 0.,
       1.4697844073989606e+03, 5.4306455106500073e+02, 0., 0., 1. ]
distortion_coefficients: !!opencv-matrix
   rows: 1
   cols: 5
   dt: d
   data: [ -5.7601403394600320e-02, 2.0476540848982781e-02,
       1.3612932045464245e-04, -5.8603897623165182e-04,
       3.1324193258530798e-03 ]
image_width: 1920
image_height: 1080
