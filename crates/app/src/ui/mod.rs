//! The debug window: what it watches (`scene`), how a command runs beside it (`window`),
//! and the egui window itself (`app`, feature `ui`).

#[cfg(feature = "ui")]
pub mod app;
pub mod scene;
pub mod window;
