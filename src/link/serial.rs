//! The serial driver: the IR transmitter (or any receiver) on a serial port, one frame per tick.

use crate::activation::Activation;
use crate::link::frame::{self, FRAME_LEN, Framing};
use crate::link::{LinkError, RobotDriver};
use crate::published::DriverState;
use crate::setting;
use serialport::TTYPort;
use std::io::Write;
use std::path::PathBuf;
use std::time::Duration;

/// `[driver.serial]`, typed as it is parsed: the settings of the serial driver. The path may be
/// empty in the file (the serial driver is not in use, or `--driver serial:PATH` names it).
#[derive(Clone, Debug, PartialEq, Eq, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SerialSettings {
    pub path: PathBuf,
    #[serde(deserialize_with = "setting::int::<_, u32, 50, 4_000_000>")]
    pub baud: u32,
    pub framing: Framing,
    /// How long one frame's write may block before it counts as failed (a stuck device must not
    /// hold up the tick schedule).
    #[serde(
        rename = "write_timeout_ms",
        deserialize_with = "setting::millis::<_, 1, 10_000>"
    )]
    pub write_timeout: Duration,
}

impl Default for SerialSettings {
    fn default() -> Self {
        SerialSettings {
            path: PathBuf::new(),
            baud: 9600,
            framing: Framing::Framed,
            write_timeout: Duration::from_millis(50),
        }
    }
}

impl SerialSettings {
    /// Time one frame occupies the line (8N1: ten bit times per byte).
    pub fn frame_time(&self) -> Duration {
        Duration::from_nanos(
            self.framing.frame_len() as u64 * 10 * 1_000_000_000 / self.baud as u64,
        )
    }
}

pub struct SerialDriver {
    settings: SerialSettings,
    port: Option<TTYPort>,
    state: DriverState,
    name: String,
}

impl SerialDriver {
    /// Opens the port; if that fails the driver starts disconnected and the streamer retries with
    /// backoff (the error is returned alongside for logging).
    pub fn new(settings: SerialSettings) -> (Self, Option<LinkError>) {
        let name = format!("serial:{}", settings.path.display());
        let mut driver = SerialDriver {
            settings,
            port: None,
            state: DriverState::Starting,
            name,
        };
        let error = driver.reconnect().err();
        (driver, error)
    }

    pub fn settings(&self) -> &SerialSettings {
        &self.settings
    }
}

impl RobotDriver for SerialDriver {
    fn name(&self) -> &str {
        &self.name
    }

    fn state(&self) -> DriverState {
        self.state
    }

    fn write(&mut self, activation: Activation) -> Result<(), LinkError> {
        let Some(port) = self.port.as_mut() else {
            return Err(LinkError::NotConnected);
        };
        let mut buffer = [0u8; FRAME_LEN];
        let bytes = frame::encode_into(self.settings.framing, activation, &mut buffer);
        match port.write_all(bytes) {
            Ok(()) => Ok(()),
            Err(source) => {
                // Closing now lets a device that comes back under the same path be reopened.
                self.port = None;
                self.state = DriverState::Reconnecting;
                Err(LinkError::Write {
                    driver: self.name.clone(),
                    source,
                })
            }
        }
    }

    fn reconnect(&mut self) -> Result<(), LinkError> {
        self.port = None;
        let path = self.settings.path.to_string_lossy().into_owned();
        // 8N1 without flow control, set explicitly: the receiver expects exactly that, and a port
        // left in another mode by a previous program must not keep it.
        match serialport::new(path, self.settings.baud)
            .data_bits(serialport::DataBits::Eight)
            .parity(serialport::Parity::None)
            .stop_bits(serialport::StopBits::One)
            .flow_control(serialport::FlowControl::None)
            .timeout(self.settings.write_timeout)
            .open_native()
        {
            Ok(port) => {
                self.port = Some(port);
                self.state = DriverState::Connected;
                Ok(())
            }
            Err(source) => {
                self.state = DriverState::Reconnecting;
                Err(LinkError::SerialOpen {
                    path: self.settings.path.clone(),
                    baud: self.settings.baud,
                    source,
                })
            }
        }
    }
}
