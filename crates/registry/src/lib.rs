//! Registered ground images, the path file and the absolute search (SPEC §3, §4).
//!
//! To come with the registry issue; this crate holds its place in the workspace and may
//! depend on the tracker (its image types and SAD kernels) and nothing else of ours.
