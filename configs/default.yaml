# projscore defaults: every key, with its default. Copy and edit; unknown keys are rejected.
# Units are in the key names (_m metres, _deg degrees, _px pixels). See projscore/config.py for docs.
seed: 0
ndt: {voxel_size_m: 0.1, floor_label: 2, floor_percentile: 5.0, min_points_per_cell: 1}
walls:
  surface_labels: [1]
  alpha_m: 0.0
  alpha_by_dataset_m: {default: 0.3, hypersim: 0.1, morphia: 0.3, scannet: 0.3}
  min_wall_height_gap_m: 0.5
  min_wall_size_cells: 20
  ransac_iterations: 1000
  max_walls: 100
reach: {resolution_m: 0.1, slice_min_m: 0.1, slice_max_m: 1.5, robot_radius_m: 0.25,
  floor_fill_cells: 1, start_in_largest_region: true}
projector:
  width_px: 1920
  height_px: 1080
  throw_ratio: 1.2
  lens_offset: 0.0
  height_m: 1.2
  tilt_min_deg: -20.0
  tilt_max_deg: 60.0
  pan_min_deg: -180.0
  pan_max_deg: 180.0
  optical_offset_m: [0.0, 0.0, 0.0]
score: {step_m: 0.2, angles: 36, d_opt_m: 3.0, d_tol_m: 5.0, aspect_w: 16, aspect_h: 9,
  autofocus: false, raycast_threads: 0}
query: {method: grid, radius_m: 2.0, pso_particles: 40, pso_iterations: 25, user_fov_deg: 90.0,
  user_max_distance_m: 5.0, user_min_distance_m: 0.5}
study: {radius_min_m: 0.2, radius_max_m: 10.0, radius_step_m: 0.2, samples_per_radius: 100,
  success_diagonal_m: 0.76708, pr_obstructed_fraction: 0.15, pr_merge_iou: 0.5, pr_min_diagonal_m: 0.76708}
synth: {image_width_px: 256, image_height_px: 192, frames_per_camera: 80, meters_per_asset_unit: 0.0254,
  scannet_max_edge_m: 0.1, morphia_points_per_m2: 400.0, scan_noise_base_m: 0.005,
  scan_noise_per_m: 0.008, scan_noise_scale: 1.0, scan_defects: true, label_error_fraction: 0.03}
batch: {workers: 1, scheduler: '', chunk_rows: 0}
# Scoring methods (left out of the config hash while at these defaults; see projscore/methods/):
# method: paper             # the method `projscore score` uses: paper, 2d-map, no-semantics, no-occlusion,
#                           # no-thin-set, no-angle, no-distance
# methods: []               # the methods `make reproduce` scores and compares (empty: all of them)
# walls: {semantics: true, thin_refit: true}    # the no-semantics and no-thin-set switches
# score: {occlusion: true, angle_term: true}    # the no-occlusion and no-angle switches
# map2d: {laser_height_m: 0.3, nominal_height_m: 2.5, min_wall_cells: 8, obstacle_depth_m: 0.6}
