//! Battery: the cell and charger model, the load model, and the firmware's monitor
//! that turns readings into status messages.

pub mod load;
pub mod model;
mod monitor;

pub use model::LipoModel;
pub use monitor::{BATT_EMPTY_VOLTS, BATT_WARNING_VOLTS, BatteryEvent, BatteryMonitor};
