# The paper's Table 1 ("Projection surface detection and pose selection ..."), as projscore runs it.
# Noise handling parameter alpha: 0.3 MORPHIA, 0.3 ScanNet, 0.1 Hypersim.
walls:
  alpha_by_dataset_m: {hypersim: 0.1, scannet: 0.3, morphia: 0.3, default: 0.3}
  min_wall_height_gap_m: 0.5     # minimum wall height for gap detection
projector:
  height_m: 1.2                  # height of the projector
  width_px: 1920                 # 16:9
  height_px: 1080
score:
  d_opt_m: 3.0                   # optimal distance to the projection surface
  d_tol_m: 5.0                   # allowed deviation from the optimal distance
  step_m: 0.2                    # brute-force grid step (paper 4.1)
  angles: 36                     # uniformly spaced yaws, 0.1745 rad apart
  aspect_w: 16
  aspect_h: 9
reach:
  slice_min_m: 0.1               # occupancy slice above the floor
  slice_max_m: 1.5
study:
  radius_min_m: 0.2
  radius_max_m: 10.0
  radius_step_m: 0.2
  samples_per_radius: 100
  success_diagonal_m: 0.76708    # 2 x 15.1 inches
