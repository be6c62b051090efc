flexvo_rig: 1
rig_frame: cam0
cameras:
  - name: cam0
    model: radtan
    width: 640
    height: 480
    fx: 500
    fy: 501
    cx: 319.5
    cy: 239.5
    distortion: [-0.28, 0.07, 0.0002, 0.00002]
    rig_from_cam: [1, 0, 0, 0,  0, 1, 0, 0,  0, 0, 1, 0,  0, 0, 0, 1]
  - name: cam1
    model: pinhole
    width: 640
    height: 480
    fx: 500
    fy: 500
    cx: 320
    cy: 240
    rig_from_cam:
      translation: [0.12, 0, 0]
      quaternion: [1, 0, 0, 0]
