//! Relative search (SPEC §2): visual odometry from the floor's texture. Two groups of
//! reference pixels are tracked between frames by a SAD search over translation and
//! rotation, and their motions are integrated into a pose.
//!
//! To come with the relative-search issue; this crate holds its place in the workspace.
