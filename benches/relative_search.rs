//! The relative search on simulator frames: one frame, both groups, one core.
//! Budget: median ≤ 1 ms; goal ≤ 0.25 ms (paper: 3.5 ms mean on a 2011 laptop).

fn main() {}
