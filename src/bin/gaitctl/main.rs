//! `gaitctl`: the client of a running gaitd (status, gait, watch, measure, capabilities).
fn main() {}
