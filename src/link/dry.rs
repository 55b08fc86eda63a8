//! Dry-run drivers: `null` accepts every activation and does nothing; `log` reports each one
//! through tracing.

use crate::activation::Activation;
use crate::link::{LinkError, RobotDriver};
use crate::published::DriverState;

/// Accepts and discards activations, counting them.
#[derive(Debug, Default)]
pub struct NullDriver {
    written: u64,
    last: Activation,
}

impl NullDriver {
    pub fn written(&self) -> u64 {
        self.written
    }

    pub fn last(&self) -> Activation {
        self.last
    }
}

impl RobotDriver for NullDriver {
    fn name(&self) -> &str {
        "null"
    }

    fn state(&self) -> DriverState {
        DriverState::Connected
    }

    fn write(&mut self, activation: Activation) -> Result<(), LinkError> {
        self.written += 1;
        self.last = activation;
        Ok(())
    }

    fn reconnect(&mut self) -> Result<(), LinkError> {
        Ok(())
    }
}

/// Logs every activation at info level (target `gaitd::link::log`), bits written least
/// significant first like the paper's text form.
#[derive(Debug, Default)]
pub struct LogDriver {
    written: u64,
}

impl RobotDriver for LogDriver {
    fn name(&self) -> &str {
        "log"
    }

    fn state(&self) -> DriverState {
        DriverState::Connected
    }

    fn write(&mut self, activation: Activation) -> Result<(), LinkError> {
        self.written += 1;
        let lsb_first = activation.0.reverse_bits();
        tracing::info!(
            target: "gaitd::link::log",
            tick = self.written,
            word = format_args!("{:#06x}", activation.0),
            bits = format_args!("{lsb_first:016b}"),
            "activation"
        );
        Ok(())
    }

    fn reconnect(&mut self) -> Result<(), LinkError> {
        Ok(())
    }
}
