//! # gyrocompass-live
//!
//! The live instrument behind `gyrocompass run`, everything that does not need the measurement
//! session: device URIs, gyro protocols as pure decoders, serial and TCP transports with
//! reconnection, table drivers behind one embedded-hal-shaped trait, device emulators on
//! pseudo-terminals, NMEA 0183 output, the journal and the runner that drives a table through a
//! cyclogram and hands every labelled sample to a [`runner::SampleSink`].
//!
//! See `docs/live.md` for wiring, protocols, options, the journal and recovery.
#![forbid(unsafe_code)]

pub mod clock;
pub mod emulator;
pub mod gyro;
pub mod journal;
pub mod nmea;
pub mod runner;
pub mod session;
pub mod table;
pub mod transport;
pub mod uri;
