//! The simulated world: the stand-in for the physical world only (floor, camera, vehicle,
//! and the person with the RC transmitter), deterministic from a seed. It implements the
//! vehicle crate's hardware traits, so that the app drives it as it drives the robot; only
//! the app (and its tests, benches and the eval) may depend on it, never the vehicle crate
//! or an algorithm crate (`tests/files/dependency_rule.rs`).
//!
//! - [`procedural`] and [`texture`]: floor textures, made or loaded from PNG;
//! - [`floor`]: regions, scattered leaves and dirt, and changes between teach and repeat;
//!   [`floor_change`]: the floor days later, wet, or under sand;
//! - [`camera`]: the camera model and its renderer;
//! - [`kinematics`]: the four-wheel-steering vehicle, and [`actuators`]: its servos, ESC and
//!   camera mount, ideal or imperfect;
//! - [`route`], [`scenario`] and [`pilot`]: the paper's routes and a virtual driver;
//! - [`world`]: all of it in lock-step, behind the vehicle crate's hardware traits.

pub mod actuators;
pub mod camera;
pub mod floor;
pub mod floor_change;
pub mod kinematics;
pub mod pilot;
pub mod procedural;
pub mod render_simd;
pub mod route;
pub mod scenario;
pub mod stats;
pub mod texture;
pub mod world;

pub use actuators::{Actuators, EscParams, Imperfection, ServoParams};
pub use camera::{CameraConfig, CameraRenderer, expected_image_motion};
pub use floor::{Appearance, Floor, Phase};
pub use floor_change::{ChangeFacts, Cover, FloorChange, Weather};
pub use kinematics::{Vehicle, VehicleModel, VehicleParams};
pub use pilot::{Pilot, PilotConfig, PilotStage};
pub use procedural::Material;
pub use route::{Route, Segment};
pub use scenario::{OUTDOOR_PERIODS, POLE_RADIUS_M, SCENARIOS, Scenario};
pub use stats::{TextureStats, texture_stats};
pub use texture::Texture;
pub use world::{SimConfig, SimWorld};

/// What can go wrong building a simulated world.
#[derive(Debug, thiserror::Error)]
pub enum SimError {
    /// A texture could not be made or loaded.
    #[error("texture {name}: {reason}")]
    Texture {
        /// File path or generator name.
        name: String,
        /// Why.
        reason: String,
    },
    /// The scenario name is not one of [`SCENARIOS`].
    #[error("unknown scenario '{0}' (expected one of: straight, indoor, outdoor, carpet)")]
    UnknownScenario(String),
}
