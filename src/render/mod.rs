//! wgpu rendering of snapshots: discs (2D), lit spheres (3D), rods and space-time diagrams (1D),
//! into any texture view, headless to PNG.
