%YAML:1.0
---
# The Robotarium overhead camera's published calibration at 1280 x 720 (ROBOTARIUM.md
# section 4), in the format of the testbed tracker's camera_calib.yml: OpenCV FileStorage
# YAML as cv::FileStorage writes it. Pinhole camera matrix K = [fx 0 cx; 0 fy cy; 0 0 1]
# in pixels (OpenCV pixel centres: (0, 0) is the centre of the top-left pixel); plumb-bob
# distortion [k1, k2, p1, p2, k3].
image_width: 1280
image_height: 720
camera_matrix: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   data: [ 975.356025, 0., 608.861038, 0., 975.110604, 368.761697, 0., 0., 1. ]
distortion_coefficients: !!opencv-matrix
   rows: 1
   cols: 5
   dt: d
   data: [ 0.035122, -0.037097, -0.001608, -0.005216, 0. ]
