//! The robot link: drivers that put activations on the robot (serial IR transmitter, parallel
//! port, simulated robot, dry runs) behind one small trait, their settings, and the streamer thread
//! that plays the active gait on a fixed period. A thin shell: it knows gaits and activations, not
//! the CGA.

pub mod clock;
pub mod dry;
pub mod frame;
pub mod histogram;
pub mod parport;
pub mod playback;
pub mod serial;
pub mod settings;
pub mod sim;
pub mod streamer;

use crate::activation::Activation;
use crate::capabilities::Capabilities;
use crate::model::Weights;
use crate::published::DriverState;
use std::path::PathBuf;

pub use settings::{DriverKind, DriverSettings, DriverSpec, LinkSettings};
pub use streamer::{GaitSender, Streamer, StreamerHandle};

/// Something that puts activations on a robot.
///
/// Drivers do not retry on their own: a failed write leaves them disconnected
/// ([`DriverState::Reconnecting`]) and the streamer calls [`RobotDriver::reconnect`] on its backoff
/// schedule, then sends relax-all before streaming resumes.
pub trait RobotDriver: Send {
    /// Short name for logs and status (`sim`, `serial:/dev/ttyUSB0`, ...).
    fn name(&self) -> &str;

    fn state(&self) -> DriverState;

    /// Widest activation the output can carry (12 or 16 bits).
    fn activation_bits(&self) -> u32 {
        16
    }

    /// Puts one activation on the actuators.
    fn write(&mut self, activation: Activation) -> Result<(), LinkError>;

    /// Every actuator relaxed.
    fn relax_all(&mut self) -> Result<(), LinkError> {
        self.write(Activation::RELAX_ALL)
    }

    /// (Re)opens the device; Ok means writes can go out again.
    fn reconnect(&mut self) -> Result<(), LinkError>;
}

impl RobotDriver for Box<dyn RobotDriver> {
    fn name(&self) -> &str {
        (**self).name()
    }
    fn state(&self) -> DriverState {
        (**self).state()
    }
    fn activation_bits(&self) -> u32 {
        (**self).activation_bits()
    }
    fn write(&mut self, activation: Activation) -> Result<(), LinkError> {
        (**self).write(activation)
    }
    fn relax_all(&mut self) -> Result<(), LinkError> {
        (**self).relax_all()
    }
    fn reconnect(&mut self) -> Result<(), LinkError> {
        (**self).reconnect()
    }
}

/// What went wrong on the link.
#[derive(Debug, thiserror::Error)]
pub enum LinkError {
    #[error("opening {}: {source}", path.display())]
    Open {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    #[error("opening serial port {} at {baud} baud: {source}", path.display())]
    SerialOpen {
        path: PathBuf,
        baud: u32,
        #[source]
        source: serialport::Error,
    },
    #[error("writing to {driver}: {source}")]
    Write {
        driver: String,
        #[source]
        source: std::io::Error,
    },
    #[error("{request} on {}: {source}", path.display())]
    Ioctl {
        path: PathBuf,
        request: &'static str,
        #[source]
        source: std::io::Error,
    },
    #[error("the device is not connected")]
    NotConnected,
    #[error("building the simulated robot's model: {0}")]
    Model(#[from] crate::model::ModelError),
    #[error("starting the streamer thread: {0}")]
    Spawn(#[source] std::io::Error),
    #[error(
        "gait activation {word:#06x} needs more than the {bits} bits that driver {driver} can carry"
    )]
    GaitTooWide {
        word: u16,
        bits: u32,
        driver: String,
    },
    #[error("the streamer thread is no longer running")]
    StreamerGone,
}

/// A driver ready for the streamer, with the simulated robot's telemetry when it is the sim.
pub struct OpenedDriver {
    pub driver: Box<dyn RobotDriver>,
    pub sim: Option<sim::SimHandle>,
    /// Why the device could not be opened at once, if so: the streamer keeps retrying.
    pub open_error: Option<LinkError>,
}

/// Builds the configured driver. `sim_capabilities` are the simulated robot's true capabilities
/// and `sim_weights` the walking model it follows (both used only by the `sim` driver, which
/// then walks as the configured `[robot] model` scores). A device that is missing is not an error
/// here: the driver starts disconnected and the streamer reconnects when it appears.
pub fn open_driver(
    settings: &DriverSettings,
    sim_capabilities: &Capabilities,
    sim_weights: Weights,
) -> Result<OpenedDriver, LinkError> {
    let (driver, sim, open_error): (Box<dyn RobotDriver>, _, _) = match settings {
        DriverSettings::Sim => {
            let model = crate::model::Model::with_weights(sim_capabilities, sim_weights)?;
            let (robot, handle) = sim::SimRobot::new(model);
            (Box::new(robot), Some(handle), None)
        }
        DriverSettings::Null => (Box::new(dry::NullDriver::default()), None, None),
        DriverSettings::Log => (Box::new(dry::LogDriver::default()), None, None),
        DriverSettings::Serial(serial) => {
            let (driver, error) = serial::SerialDriver::new(serial.clone());
            (Box::new(driver), None, error)
        }
        DriverSettings::Parport(parport) => {
            let (driver, error) = parport::ParportDriver::new(parport.clone());
            (Box::new(driver), None, error)
        }
    };
    Ok(OpenedDriver {
        driver,
        sim,
        open_error,
    })
}
