tracker.huber_k=2
rig_model: stereo3
pairs: all+S
keyframe: {distance: 0.12, angle_deg: 8}
tracker:
  noise_sigma: 4
mapper:
  max_var: 0.25
