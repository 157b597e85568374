# projscore defaults: every key, with its default and what it means. Generated from the dataclasses of
# projscore/config.py by `make configs` (projscore config --defaults); do not edit by hand.
# Copy and edit a few keys for a config of your own: unknown keys are rejected.

# Seed of every random choice (RANSAC, sampling, PSO, synthetic scenes).
seed: 0

# Building the NDT voxel map from labelled points.
ndt:
  # Edge length of an NDT cell, metres.
  voxel_size_m: 0.1
  # NYU40 id of the floor class (used for the floor height).
  floor_label: 2
  # Floor height = this percentile of the z of floor-labelled cell means (low: warped or noisy floors).
  floor_percentile: 5.0
  # Cells with fewer points are dropped.
  min_points_per_cell: 1

# Wall extraction, Algorithm 1 of the paper.
walls:
  # NYU40 ids whose cells are projection-surface candidates (default: wall).
  surface_labels: [1]
  # RANSAC thick-inlier threshold alpha, metres; 0 = take it from alpha_by_dataset_m.
  alpha_m: 0.0
  # alpha per dataset profile (paper Table 1), metres; ``default`` for the rest.
  alpha_by_dataset_m: {default: 0.3, hypersim: 0.1, morphia: 0.3, scannet: 0.3}
  # A column of wall lower than this splits the segment (gap detection), metres.
  min_wall_height_gap_m: 0.5
  # Stop when the thin inlier set has fewer cells than this.
  min_wall_size_cells: 20
  # RANSAC hypotheses per wall.
  ransac_iterations: 1000
  # Safety bound on the number of walls per scene.
  max_walls: 100
  # False (ablation ``no-semantics``): every occupied cell but floor and ceiling is a wall candidate,
  # so every vertical planar structure (pictures, doors, TVs, windows, cabinet fronts) can become a wall.
  semantics: true
  # False (ablation ``no-thin-set``): Algorithm 1 without the B_thin refit: the wall line is the thick
  # RANSAC line and the surface cells are the whole thick set.
  thin_refit: true
  # Kinds of surface an image may be projected on (:data:`projscore.types.SURFACE_CLASS_LABELS`): ``wall``
  # (the cells of ``surface_labels``), ``door`` and the large vertical faces of furniture (``cabinet``,
  # ``bookshelf``, ``dresser``, ``refrigerator``, ``otherfurniture``).  Each kind other than ``wall`` is
  # found after the walls, by the same RANSAC and gap rules on its own cells, with its own minimum size
  # (``class_min_area_m2``).  Pictures, TVs, mirrors, windows and whiteboards cannot be named.
  surface_classes: [wall]
  # Smallest thin face, m^2, of a segment of each surface kind other than ``wall`` (which keeps
  # ``min_wall_size_cells``); a kind not listed uses ``min_wall_size_cells``.
  class_min_area_m2: {bookshelf: 0.6, cabinet: 0.6, door: 1.0, dresser: 0.5, otherfurniture: 0.8, refrigerator: 0.8}
  # True: each wall keeps the mean colour of its thin cells (``walls.npz``), which the appearance
  # factor of the score (``score.appearance``) reads.
  store_colours: false

# Occupancy grid and reachability (paper 4.1).
reach:
  # 2D grid cell size, metres.
  resolution_m: 0.1
  # Lower bound of the obstacle slice above the floor, metres.
  slice_min_m: 0.1
  # Upper bound of the obstacle slice above the floor, metres.
  slice_max_m: 1.5
  # Obstacles are inflated by this radius, metres.
  robot_radius_m: 0.25
  # Morphological closing of the observed floor (iterations of a 3x3 element): fills unknown holes up to
  # about twice this many cells wide that sparse scans leave in the floor; 0 = off.
  floor_fill_cells: 1
  # Start at the cell nearest the floor centroid within the largest connected traversable region
  # (False: nearest over all traversable cells, the paper's literal rule, which can pick a closed pocket).
  start_in_largest_region: true

# Projector intrinsics, pan-tilt unit and mount (a small portable projector).
projector:
  # Projector image width, pixels.
  width_px: 1920
  # Projector image height, pixels.
  height_px: 1080
  # Throw distance / image width; fx = throw_ratio * width_px (horizontal FOV ~45 deg).
  throw_ratio: 1.2
  # Vertical lens offset as a fraction of half the image height (0 = centred, 1 = image above axis).
  lens_offset: 0.0
  # Height of the optical centre above the floor, metres (paper Table 1).
  height_m: 1.2
  # Lowest PTU tilt (negative = down), degrees.
  tilt_min_deg: -20.0
  # Highest PTU tilt, degrees.
  tilt_max_deg: 60.0
  # PTU pan limit relative to the robot heading, degrees (-180..180 = free).
  pan_min_deg: -180.0
  # PTU pan limit relative to the robot heading, degrees.
  pan_max_deg: 180.0
  # Optical centre relative to the tilt axis in the tilted frame (forward, left, up), metres.
  optical_offset_m: [0.0, 0.0, 0.0]

# The pose score (paper 3.1.3) and the brute-force grid.
score:
  # Grid step between positions, metres.
  step_m: 0.2
  # Number of uniformly spaced yaws.
  angles: 36
  # Optimal (focus) distance to the surface, metres.
  d_opt_m: 3.0
  # Allowed deviation from d_opt, metres.
  d_tol_m: 5.0
  # Image aspect ratio, width part.
  aspect_w: 16
  # Image aspect ratio, height part.
  aspect_h: 9
  # True: the distance factor is 1 (a projector with auto-focus).
  autofocus: false
  # Threads per Open3D ray-casting call (0 = OMP_NUM_THREADS if set, else all cores; results never depend on it).
  raycast_threads: 0
  # False (ablation ``no-occlusion``): no visibility test; every wall cell in the field of view is usable.
  occlusion: true
  # False (ablation ``no-angle``): the incidence factor ``|sin(wall_angle - pose_angle)|`` is 1.
  angle_term: true
  # True: the appearance factor of :mod:`projscore.appearance` (on walls with colours,
  # ``walls.store_colours``): cells darker than ``luminance_floor`` or more textured than
  # ``texture_ceiling`` cannot hold the image, and the score is scaled by the image's mean suitability.
  # A wall without colours (a scan without them) is not judged: it scores as in the paper.
  appearance: false
  # Lowest relative luminance (cell luminance / the scene's brightest wall colour) of a usable cell.
  # Physical reading in :mod:`projscore.appearance`: ``pi * A * L_min / (N * r_ref)``.
  luminance_floor: 0.35
  # Highest texture (standard deviation of relative luminance over the cell and its neighbours) of a
  # usable cell: the Weber contrast of a pattern that still leaves the image readable.
  texture_ceiling: 0.12
  # Weight of the colour term in the suitability (``1 - colour_weight * saturation``; 0 = ignore colour).
  colour_weight: 0.5
  # Viewing height above the floor, metres (seated about 1.2, standing about 1.6); 0 = no preference.
  # The factor is ``1 - min(1, max(0, |z_c - eye| - eye_tolerance_m) / eye_falloff_m)`` of the image
  # centre height ``z_c``.
  eye_height_m: 0.0
  # Image centres within this of the eye height keep their score, metres.
  eye_tolerance_m: 0.3
  # Beyond the tolerance the factor falls linearly to 0 over this many metres.
  eye_falloff_m: 1.5

# Best pose near a point: grid lookup or particle swarm optimisation.
query:
  # ``grid`` (precomputed scores) or ``pso`` (live score evaluations).
  method: grid
  # Search radius around the query point, metres.
  radius_m: 2.0
  # PSO swarm size.
  pso_particles: 40
  # PSO iterations (evaluations <= particles * iterations).
  pso_iterations: 25
  # Robot camera field of view used by ``--user``, degrees.
  user_fov_deg: 90.0
  # With ``--user``: the user must be at most this far from the robot, metres.
  user_max_distance_m: 5.0
  # With ``--user``: the robot keeps at least this distance from the user, metres.
  user_min_distance_m: 0.5

# The paper's studies (section 4).
study:
  # Smallest search radius of Figure 3a/3b, metres.
  radius_min_m: 0.2
  # Largest search radius, metres.
  radius_max_m: 10.0
  # Step between search radii, metres.
  radius_step_m: 0.2
  # Random reachable start poses per radius.
  samples_per_radius: 100
  # Success when the surface diagonal is at least 2 x 15.1 inches, metres.
  success_diagonal_m: 0.76708
  # A surface is a false positive above this obstructed fraction.
  pr_obstructed_fraction: 0.15
  # Rectangles on one wall with IoU above this merge into one surface.
  pr_merge_iou: 0.5
  # A missed free region needs room for this diagonal to be a false negative, metres.
  pr_min_diagonal_m: 0.76708

# The synthetic home generator.
synth:
  # Rendered image width for the hypersim profile, pixels.
  image_width_px: 256
  # Rendered image height, pixels.
  image_height_px: 192
  # Frames per camera trajectory (hypersim profile).
  frames_per_camera: 80
  # Hypersim profile: metres per asset unit written to metadata_scene.csv (not 1, so units are exercised).
  meters_per_asset_unit: 0.0254
  # ScanNet profile: the mesh is tessellated to this edge length before noise and holes, metres.
  scannet_max_edge_m: 0.1
  # MORPHIA profile: points sampled per square metre of surface.
  morphia_points_per_m2: 400.0
  # Scan profiles: depth noise standard deviation at the scanner, metres.
  scan_noise_base_m: 0.005
  # ScanNet profile: growth of the depth noise standard deviation per metre of range.
  scan_noise_per_m: 0.008
  # Multiplies all scan depth noise (0 = exact surfaces).
  scan_noise_scale: 1.0
  # Scan profiles: cut holes, wall tops, ceiling, and flip labels at object borders.
  scan_defects: true
  # Scan profiles: at most this fraction of points/vertices get a neighbouring object's label.
  label_error_fraction: 0.03
  # Scan profiles: every wall face gets a finish (light or dark paint, a strong colour, wallpaper,
  # tiles; :mod:`projscore.synth.paint`) in the scan's colours, and the ground truth records where it is
  # suitable.  Drawn from a random stream of its own: the geometry is the same as without it.
  paint_walls: true
  # The ground truth also lists the flat fronts of closed doors and box furniture (wardrobes,
  # cabinets, dressers, refrigerators) with their free regions (``surfaces`` in ground_truth.json).
  object_surfaces: true

# Running stages over scenes.
batch:
  # 1 = serial in this process; N > 1 = a local Dask cluster of N processes.
  workers: 1
  # Address of an existing Dask scheduler (overrides workers).
  scheduler: ''
  # Split a scene's scoring into chunks of this many grid rows (0 = whole scene).
  chunk_rows: 0

# The scoring method (:data:`projscore.methods.METHODS`): ``paper`` or a baseline or ablation.
method: paper

# The scoring methods ``make reproduce`` scores and compares side by side (``paper`` always);
# empty: every method of :data:`projscore.methods.METHODS`.
methods: []

# The ``2d-map`` method: what a robot with a 2D laser occupancy map knows (Stricker et al. 2015).
map2d:
  # Height of the laser scan plane above the floor, metres: the map is the layer of cells it cuts.
  laser_height_m: 0.3
  # Every wall is assumed free and flat from the floor to this height, metres.
  nominal_height_m: 2.5
  # Stop fitting lines when a line has fewer occupied map cells than this.
  min_wall_cells: 8
  # An occupied cell of the slice at most this far in front of a wall blocks its columns behind it, metres.
  obstacle_depth_m: 0.6

# The ``whole-walls`` method's wall model (:mod:`projscore.wall_model`): one wall per physical wall, from
# the map's wall instances, merged across explained gaps.
whole_walls:
  # A cell is an inlier of a plane of its group when its mean lies this close to it, metres (capped at
  # alpha); the plane is chosen and refitted on the cells within half of it.
  plane_distance_m: 0.1
  # At most this many cells' own planes are tried per plane of a group.
  max_hypotheses: 256
  # A cell whose NDT normal is further than this from a plane's is no inlier of it, degrees.
  normal_angle_deg: 30.0
  # A plane's cells split into pieces where consecutive cells along it are further apart, metres.
  split_gap_m: 0.35
  # Fewest cells of a piece and of a wall's line.
  min_piece_cells: 6
  # Shortest piece and wall kept, metres.
  min_length_m: 0.25
  # Fewest surface (thin) cells of a wall; a smaller one's cells stay obstacles (B_other).
  min_surface_cells: 20
  # Pieces this close in direction may be one wall, degrees.
  merge_angle_deg: 8.0
  # Each piece's middle must lie this close to the other's line for them to be one wall, metres.
  merge_offset_m: 0.12
  # Longest gap bridged between two pieces of one wall, metres.
  max_bridge_m: 3.0
  # Floor this far beyond the wall line inside a gap makes it a passage (kept), metres.
  passage_depth_m: 0.4
  # Non-wall cells up to this far in front of a bridged gap name it ``furniture``, metres.
  front_depth_m: 0.6
  # A wall's surface (thin) cells lie this close to its line or to their own piece's plane, metres;
  # non-wall cells this far and half a cell behind its line are fixtures in it (doors, windows, pictures).
  thin_distance_m: 0.1
  # Wall cells with an obstacle cell this close in front or a fixture in the wall's band are no surface,
  # metres: furniture up to 0.6 m before a wall (a chair back, a bed's edge, a shelf) stands between the
  # image and anyone looking at it, and a cell's mean lies up to half a cell inside the object's face.
  hidden_depth_m: 0.65
  # A wall's 3D plane (of its surface cells' means) leans at most this far from vertical, degrees.
  max_tilt_deg: 10.0
