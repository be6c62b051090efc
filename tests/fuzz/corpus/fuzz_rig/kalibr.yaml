cam0:
  camera_model: pinhole
  intrinsics: [458.6, 457.3, 367.2, 248.4]
  resolution: [752, 480]
  distortion_model: radtan
  distortion_coeffs: [-0.28, 0.07, 0.0002, 0.00002]
cam1:
  camera_model: pinhole
  intrinsics: [457.6, 456.1, 379.9, 255.2]
  resolution: [752, 480]
  distortion_model: equidistant
  distortion_coeffs: [0.01, -0.02, 0.003, -0.001]
  T_cn_cnm1:
  - [1, 0, 0, -0.11]
  - [0, 1, 0, 0]
  - [0, 0, 1, 0]
  - [0, 0, 0, 1]
