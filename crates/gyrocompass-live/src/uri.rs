//! The device URIs of `gyrocompass run`: `--gyro`, `--table` and `--nmea` parsed into typed
//! configurations. Every error names the URI and the part of it that is wrong.
//!
//! ```text
//! --gyro  sim | sim:PRESET
//!         kvh1750:PATH[?baud=921600&axis=z&mode=rate|delta&unit=radps|dps|dph&rate_hz=1000]
//!         tcp://HOST:PORT?format=kvh1750[&axis=..&mode=..&unit=..&rate_hz=..]
//!         dsp3000:PATH[?baud=38400&mode=rate|delta&unit=dps|radps|dph&rate_hz=100]
//!         ascii:PATH[?baud=..&unit=dph|dps|radps&rate_hz=..]
//! --table sim | grbl:PATH[?baud=115200] | manual
//! --nmea  udp://HOST:PORT | tcp-listen://HOST:PORT | serial:PATH[?baud=4800]
//! ```
//! Parameters may be separated by `&` or `?` (`ascii:log.txt?unit=dph&rate_hz=1` and
//! `ascii:log.txt&unit=dph` both parse); a parameter a format does not use is an error, not
//! silently ignored.

use std::path::PathBuf;

use gyrocompass_core::units::RateUnit;

/// Default baud rate of a KVH DSP-1750/1760 (its factory setting).
pub const KVH1750_DEFAULT_BAUD: u32 = 921_600;
/// Default output rate of a KVH DSP-1750/1760, Hz (its factory setting).
pub const KVH1750_DEFAULT_RATE_HZ: f64 = 1000.0;
/// Default baud rate of a KVH DSP-3000.
pub const DSP3000_DEFAULT_BAUD: u32 = 38_400;
/// Default output rate of a KVH DSP-3000, Hz.
pub const DSP3000_DEFAULT_RATE_HZ: f64 = 100.0;
/// Default baud rate of an ASCII gyro line.
pub const ASCII_DEFAULT_BAUD: u32 = 115_200;
/// Default baud rate of a GRBL controller (GRBL 1.1's compiled-in default).
pub const GRBL_DEFAULT_BAUD: u32 = 115_200;
/// Default baud rate of an NMEA 0183 serial output (the standard's 4800).
pub const NMEA_DEFAULT_BAUD: u32 = 4800;

/// An error in a device URI.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum UriError {
    /// The scheme (the part before `:`) is not one this option knows.
    #[error("{option} {uri:?}: unknown scheme {scheme:?} (expected one of: {expected})")]
    UnknownScheme {
        /// The command-line option (`--gyro`, `--table`, `--nmea`).
        option: &'static str,
        /// The whole URI.
        uri: String,
        /// The scheme found.
        scheme: String,
        /// The schemes accepted.
        expected: &'static str,
    },
    /// A device path is missing after the scheme.
    #[error("{option} {uri:?}: missing the device path after {scheme:?}")]
    MissingPath {
        /// The command-line option.
        option: &'static str,
        /// The whole URI.
        uri: String,
        /// The scheme.
        scheme: String,
    },
    /// `HOST:PORT` is malformed.
    #[error("{option} {uri:?}: address {address:?}: {reason}")]
    BadAddress {
        /// The command-line option.
        option: &'static str,
        /// The whole URI.
        uri: String,
        /// The address part.
        address: String,
        /// What is wrong.
        reason: String,
    },
    /// A query parameter has a bad value.
    #[error("{option} {uri:?}: parameter {key}={value:?}: {reason}")]
    BadParameter {
        /// The command-line option.
        option: &'static str,
        /// The whole URI.
        uri: String,
        /// The parameter name.
        key: String,
        /// Its value.
        value: String,
        /// What is wrong, with the accepted values.
        reason: String,
    },
    /// A query parameter is not used by this kind of device.
    #[error("{option} {uri:?}: unknown parameter {key:?} (this device takes: {accepted})")]
    UnknownParameter {
        /// The command-line option.
        option: &'static str,
        /// The whole URI.
        uri: String,
        /// The parameter name.
        key: String,
        /// The parameters this device takes.
        accepted: &'static str,
    },
    /// A required query parameter is missing.
    #[error("{option} {uri:?}: missing parameter {key}")]
    MissingParameter {
        /// The command-line option.
        option: &'static str,
        /// The whole URI.
        uri: String,
        /// The parameter name.
        key: &'static str,
    },
}

/// Which gyro axis of a multi-axis unit is the sensitive axis of the north finder.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum GyroAxis {
    /// Gyro x (bytes 4–7 of a KVH 1750 frame).
    X,
    /// Gyro y (bytes 8–11).
    Y,
    /// Gyro z (bytes 12–15).
    Z,
}

impl GyroAxis {
    /// 0, 1, 2 for x, y, z.
    pub fn index(self) -> usize {
        match self {
            GyroAxis::X => 0,
            GyroAxis::Y => 1,
            GyroAxis::Z => 2,
        }
    }
}

/// What the gyro outputs per sample.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum OutputMode {
    /// Angular rate in the configured unit.
    Rate,
    /// Angle increment over one sample interval (the unit's angle: rad for `radps`, ° for `dps`
    /// and `dph`); divided by the nominal interval to give a rate.
    Delta,
}

/// The wire format of a gyro.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum GyroFormat {
    /// KVH DSP-1750/1760 36-byte binary frames.
    Kvh1750,
    /// KVH DSP-3000 ASCII lines `"<value> <valid>\r\n"`.
    Dsp3000,
    /// One reading a line: `rate` or `time_s,rate`.
    Ascii,
}

impl GyroFormat {
    /// The name in URIs and the journal.
    pub fn name(self) -> &'static str {
        match self {
            GyroFormat::Kvh1750 => "kvh1750",
            GyroFormat::Dsp3000 => "dsp3000",
            GyroFormat::Ascii => "ascii",
        }
    }
}

/// How a device is reached.
#[derive(Debug, Clone, PartialEq)]
pub enum Link {
    /// A serial device (or a pseudo-terminal) at a baud rate.
    Serial {
        /// The device path, e.g. `/dev/ttyUSB0`.
        path: PathBuf,
        /// Baud rate.
        baud: u32,
    },
    /// A TCP server (e.g. a serial-to-Ethernet converter) the instrument connects to.
    Tcp {
        /// Host name or address.
        host: String,
        /// Port.
        port: u16,
    },
}

/// A real gyro: wire format, link and how to read its numbers.
#[derive(Debug, Clone, PartialEq)]
pub struct GyroDevice {
    /// The wire format.
    pub format: GyroFormat,
    /// Where the bytes come from.
    pub link: Link,
    /// The sensitive axis (KVH 1750 only; single-axis formats have one).
    pub axis: GyroAxis,
    /// Rate or delta angle.
    pub mode: OutputMode,
    /// Unit of the numbers on the wire (the angle unit's rate for delta mode).
    pub unit: RateUnit,
    /// Nominal output rate, Hz: the timestamp rule and delta mode use it. `None` only for an
    /// ASCII gyro whose lines carry their own time.
    pub rate_hz: Option<f64>,
}

impl GyroDevice {
    /// The nominal sample interval, s, when the rate is known.
    pub fn interval_s(&self) -> Option<f64> {
        self.rate_hz.map(|hz| 1.0 / hz)
    }
}

/// `--gyro`.
#[derive(Debug, Clone, PartialEq)]
pub enum GyroUri {
    /// The simulator with a preset (`None`: the default preset).
    Sim {
        /// The preset name, e.g. `cvg43-paper`.
        preset: Option<String>,
    },
    /// A real (or emulated) device.
    Device(GyroDevice),
}

/// `--table`.
#[derive(Debug, Clone, PartialEq)]
pub enum TableUri {
    /// The simulator's table.
    Sim,
    /// A GRBL 1.1 controller on a serial device.
    Grbl {
        /// The device path.
        path: PathBuf,
        /// Baud rate.
        baud: u32,
    },
    /// A table turned by hand; the terminal asks for each position.
    Manual,
}

/// One `--nmea` output.
#[derive(Debug, Clone, PartialEq)]
pub enum NmeaUri {
    /// UDP datagrams to `HOST:PORT` (one sentence each).
    Udp {
        /// Host.
        host: String,
        /// Port.
        port: u16,
    },
    /// A TCP server on `HOST:PORT` that sends every sentence to every connected client.
    TcpListen {
        /// Host (address to bind).
        host: String,
        /// Port (0: any free port).
        port: u16,
    },
    /// A serial port.
    Serial {
        /// Device path.
        path: PathBuf,
        /// Baud rate.
        baud: u32,
    },
}

struct Parts<'a> {
    option: &'static str,
    uri: &'a str,
    scheme: &'a str,
    body: &'a str,
    params: Vec<(&'a str, &'a str)>,
}

impl<'a> Parts<'a> {
    fn split(option: &'static str, uri: &'a str) -> Parts<'a> {
        let (scheme, rest) = match uri.find(':') {
            Some(i) => (&uri[..i], &uri[i + 1..]),
            None => (uri, ""),
        };
        let rest = rest.strip_prefix("//").unwrap_or(rest);
        let cut = rest.find(['?', '&']).unwrap_or(rest.len());
        let body = &rest[..cut];
        let params = rest[cut..]
            .split(['?', '&'])
            .filter(|p| !p.is_empty())
            .map(|p| match p.find('=') {
                Some(i) => (&p[..i], &p[i + 1..]),
                None => (p, ""),
            })
            .collect();
        Parts {
            option,
            uri,
            scheme,
            body,
            params,
        }
    }

    fn check_known(&self, accepted: &'static str) -> Result<(), UriError> {
        for (key, _) in &self.params {
            if !accepted.split(", ").any(|a| a == *key) {
                return Err(UriError::UnknownParameter {
                    option: self.option,
                    uri: self.uri.to_string(),
                    key: (*key).to_string(),
                    accepted,
                });
            }
        }
        Ok(())
    }

    fn get(&self, key: &str) -> Option<&'a str> {
        self.params
            .iter()
            .rev()
            .find(|(k, _)| *k == key)
            .map(|(_, v)| *v)
    }

    fn bad(&self, key: &str, value: &str, reason: impl Into<String>) -> UriError {
        UriError::BadParameter {
            option: self.option,
            uri: self.uri.to_string(),
            key: key.to_string(),
            value: value.to_string(),
            reason: reason.into(),
        }
    }

    fn path(&self) -> Result<PathBuf, UriError> {
        if self.body.is_empty() {
            return Err(UriError::MissingPath {
                option: self.option,
                uri: self.uri.to_string(),
                scheme: self.scheme.to_string(),
            });
        }
        Ok(PathBuf::from(self.body))
    }

    fn baud(&self, default: u32) -> Result<u32, UriError> {
        match self.get("baud") {
            None => Ok(default),
            Some(v) => match v.parse::<u32>() {
                Ok(b) if (50..=12_000_000).contains(&b) => Ok(b),
                _ => Err(self.bad("baud", v, "expected a baud rate from 50 to 12000000")),
            },
        }
    }

    fn address(&self) -> Result<(String, u16), UriError> {
        let bad = |reason: &str| UriError::BadAddress {
            option: self.option,
            uri: self.uri.to_string(),
            address: self.body.to_string(),
            reason: reason.to_string(),
        };
        let i = self
            .body
            .rfind(':')
            .ok_or_else(|| bad("expected HOST:PORT"))?;
        let host = self.body[..i].trim_start_matches('[').trim_end_matches(']');
        if host.is_empty() {
            return Err(bad("the host is empty"));
        }
        let port = self.body[i + 1..]
            .parse::<u16>()
            .map_err(|_| bad("the port is not a number from 0 to 65535"))?;
        Ok((host.to_string(), port))
    }
}

fn parse_unit(parts: &Parts<'_>, default: RateUnit) -> Result<RateUnit, UriError> {
    match parts.get("unit") {
        None => Ok(default),
        Some(v) => {
            RateUnit::parse(v).ok_or_else(|| parts.bad("unit", v, "expected dph, dps or radps"))
        }
    }
}

fn parse_mode(parts: &Parts<'_>) -> Result<OutputMode, UriError> {
    match parts.get("mode") {
        None | Some("rate") => Ok(OutputMode::Rate),
        Some("delta") => Ok(OutputMode::Delta),
        Some(v) => Err(parts.bad("mode", v, "expected rate or delta")),
    }
}

fn parse_axis(parts: &Parts<'_>) -> Result<GyroAxis, UriError> {
    match parts.get("axis") {
        None | Some("z") => Ok(GyroAxis::Z),
        Some("x") => Ok(GyroAxis::X),
        Some("y") => Ok(GyroAxis::Y),
        Some(v) => Err(parts.bad("axis", v, "expected x, y or z")),
    }
}

fn parse_rate_hz(parts: &Parts<'_>, default: Option<f64>) -> Result<Option<f64>, UriError> {
    match parts.get("rate_hz") {
        None => Ok(default),
        Some(v) => match v.parse::<f64>() {
            Ok(hz) if hz.is_finite() && hz > 0.0 && hz <= 100_000.0 => Ok(Some(hz)),
            _ => Err(parts.bad("rate_hz", v, "expected a rate in Hz, > 0 and ≤ 100000")),
        },
    }
}

const KVH_PARAMS: &str = "baud, axis, mode, unit, rate_hz";
const KVH_TCP_PARAMS: &str = "format, axis, mode, unit, rate_hz";
const DSP3000_PARAMS: &str = "baud, mode, unit, rate_hz";
const ASCII_PARAMS: &str = "baud, unit, rate_hz";

impl GyroUri {
    /// Parses a `--gyro` URI.
    ///
    /// # Errors
    /// [`UriError`] naming the URI and the bad scheme, path, address or parameter.
    pub fn parse(uri: &str) -> Result<Self, UriError> {
        let parts = Parts::split("--gyro", uri);
        match parts.scheme {
            "sim" => {
                parts.check_known("")?;
                let preset = (!parts.body.is_empty()).then(|| parts.body.to_string());
                Ok(GyroUri::Sim { preset })
            }
            "kvh1750" => {
                parts.check_known(KVH_PARAMS)?;
                Ok(GyroUri::Device(GyroDevice {
                    format: GyroFormat::Kvh1750,
                    link: Link::Serial {
                        path: parts.path()?,
                        baud: parts.baud(KVH1750_DEFAULT_BAUD)?,
                    },
                    axis: parse_axis(&parts)?,
                    mode: parse_mode(&parts)?,
                    unit: parse_unit(&parts, RateUnit::Radps)?,
                    rate_hz: parse_rate_hz(&parts, Some(KVH1750_DEFAULT_RATE_HZ))?,
                }))
            }
            "tcp" => {
                parts.check_known(KVH_TCP_PARAMS)?;
                let (host, port) = parts.address()?;
                match parts.get("format") {
                    Some("kvh1750") => {}
                    None => {
                        return Err(UriError::MissingParameter {
                            option: parts.option,
                            uri: uri.to_string(),
                            key: "format",
                        })
                    }
                    Some(v) => return Err(parts.bad("format", v, "expected kvh1750")),
                }
                Ok(GyroUri::Device(GyroDevice {
                    format: GyroFormat::Kvh1750,
                    link: Link::Tcp { host, port },
                    axis: parse_axis(&parts)?,
                    mode: parse_mode(&parts)?,
                    unit: parse_unit(&parts, RateUnit::Radps)?,
                    rate_hz: parse_rate_hz(&parts, Some(KVH1750_DEFAULT_RATE_HZ))?,
                }))
            }
            "dsp3000" => {
                parts.check_known(DSP3000_PARAMS)?;
                Ok(GyroUri::Device(GyroDevice {
                    format: GyroFormat::Dsp3000,
                    link: Link::Serial {
                        path: parts.path()?,
                        baud: parts.baud(DSP3000_DEFAULT_BAUD)?,
                    },
                    axis: GyroAxis::Z,
                    mode: parse_mode(&parts)?,
                    unit: parse_unit(&parts, RateUnit::Dps)?,
                    rate_hz: parse_rate_hz(&parts, Some(DSP3000_DEFAULT_RATE_HZ))?,
                }))
            }
            "ascii" => {
                parts.check_known(ASCII_PARAMS)?;
                Ok(GyroUri::Device(GyroDevice {
                    format: GyroFormat::Ascii,
                    link: Link::Serial {
                        path: parts.path()?,
                        baud: parts.baud(ASCII_DEFAULT_BAUD)?,
                    },
                    axis: GyroAxis::Z,
                    mode: OutputMode::Rate,
                    unit: parse_unit(&parts, RateUnit::Dph)?,
                    rate_hz: parse_rate_hz(&parts, None)?,
                }))
            }
            scheme => Err(UriError::UnknownScheme {
                option: "--gyro",
                uri: uri.to_string(),
                scheme: scheme.to_string(),
                expected: "sim, kvh1750, tcp, dsp3000, ascii",
            }),
        }
    }
}

impl TableUri {
    /// Parses a `--table` URI.
    ///
    /// # Errors
    /// [`UriError`] naming the URI and the bad part.
    pub fn parse(uri: &str) -> Result<Self, UriError> {
        let parts = Parts::split("--table", uri);
        match parts.scheme {
            "sim" | "manual" => {
                parts.check_known("")?;
                if !parts.body.is_empty() {
                    return Err(UriError::UnknownScheme {
                        option: "--table",
                        uri: uri.to_string(),
                        scheme: uri.to_string(),
                        expected: "sim, grbl:PATH, manual",
                    });
                }
                Ok(if parts.scheme == "sim" {
                    TableUri::Sim
                } else {
                    TableUri::Manual
                })
            }
            "grbl" => {
                parts.check_known("baud")?;
                Ok(TableUri::Grbl {
                    path: parts.path()?,
                    baud: parts.baud(GRBL_DEFAULT_BAUD)?,
                })
            }
            scheme => Err(UriError::UnknownScheme {
                option: "--table",
                uri: uri.to_string(),
                scheme: scheme.to_string(),
                expected: "sim, grbl:PATH, manual",
            }),
        }
    }
}

impl NmeaUri {
    /// Parses a `--nmea` URI.
    ///
    /// # Errors
    /// [`UriError`] naming the URI and the bad part.
    pub fn parse(uri: &str) -> Result<Self, UriError> {
        let parts = Parts::split("--nmea", uri);
        match parts.scheme {
            "udp" | "tcp-listen" => {
                parts.check_known("")?;
                let (host, port) = parts.address()?;
                Ok(if parts.scheme == "udp" {
                    NmeaUri::Udp { host, port }
                } else {
                    NmeaUri::TcpListen { host, port }
                })
            }
            "serial" => {
                parts.check_known("baud")?;
                Ok(NmeaUri::Serial {
                    path: parts.path()?,
                    baud: parts.baud(NMEA_DEFAULT_BAUD)?,
                })
            }
            scheme => Err(UriError::UnknownScheme {
                option: "--nmea",
                uri: uri.to_string(),
                scheme: scheme.to_string(),
                expected: "udp://HOST:PORT, tcp-listen://HOST:PORT, serial:PATH",
            }),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn kvh_serial_with_every_option() {
        let g = GyroUri::parse(
            "kvh1750:/dev/ttyUSB0?baud=460800&axis=x&mode=delta&unit=dps&rate_hz=200",
        )
        .unwrap();
        assert_eq!(
            g,
            GyroUri::Device(GyroDevice {
                format: GyroFormat::Kvh1750,
                link: Link::Serial {
                    path: "/dev/ttyUSB0".into(),
                    baud: 460_800
                },
                axis: GyroAxis::X,
                mode: OutputMode::Delta,
                unit: RateUnit::Dps,
                rate_hz: Some(200.0),
            })
        );
    }

    #[test]
    fn kvh_defaults_are_the_factory_settings() {
        let GyroUri::Device(d) = GyroUri::parse("kvh1750:/dev/ttyS3").unwrap() else {
            panic!("a device")
        };
        assert_eq!(
            d.link,
            Link::Serial {
                path: "/dev/ttyS3".into(),
                baud: 921_600
            }
        );
        assert_eq!(
            (d.axis, d.mode, d.unit),
            (GyroAxis::Z, OutputMode::Rate, RateUnit::Radps)
        );
        assert_eq!(d.rate_hz, Some(1000.0));
    }

    #[test]
    fn tcp_needs_the_format() {
        let GyroUri::Device(d) =
            GyroUri::parse("tcp://10.0.0.5:4001?format=kvh1750&axis=y").unwrap()
        else {
            panic!("a device")
        };
        assert_eq!(
            d.link,
            Link::Tcp {
                host: "10.0.0.5".into(),
                port: 4001
            }
        );
        assert_eq!(d.axis, GyroAxis::Y);
        assert!(matches!(
            GyroUri::parse("tcp://h:1"),
            Err(UriError::MissingParameter { key: "format", .. })
        ));
        let e = GyroUri::parse("tcp://h:99999?format=kvh1750").unwrap_err();
        assert!(e.to_string().contains("port"), "{e}");
    }

    #[test]
    fn sim_presets_dsp3000_and_ascii() {
        assert_eq!(
            GyroUri::parse("sim").unwrap(),
            GyroUri::Sim { preset: None }
        );
        assert_eq!(
            GyroUri::parse("sim:cvg43-paper").unwrap(),
            GyroUri::Sim {
                preset: Some("cvg43-paper".into())
            }
        );
        let GyroUri::Device(d) = GyroUri::parse("dsp3000:/dev/ttyUSB1").unwrap() else {
            panic!()
        };
        assert_eq!(
            (d.format, d.unit, d.rate_hz),
            (GyroFormat::Dsp3000, RateUnit::Dps, Some(100.0))
        );
        assert_eq!(
            d.link,
            Link::Serial {
                path: "/dev/ttyUSB1".into(),
                baud: 38_400
            }
        );
        let GyroUri::Device(a) = GyroUri::parse("ascii:/tmp/g&unit=radps&rate_hz=10").unwrap()
        else {
            panic!()
        };
        assert_eq!((a.unit, a.rate_hz), (RateUnit::Radps, Some(10.0)));
    }

    #[test]
    fn errors_name_the_bad_part() {
        let e = GyroUri::parse("kvh1750:/dev/x?axis=w").unwrap_err();
        assert!(
            matches!(&e, UriError::BadParameter { key, value, .. } if key == "axis" && value == "w")
        );
        assert!(e.to_string().contains("--gyro"));
        let e = GyroUri::parse("kvh1750:/dev/x?speed=3").unwrap_err();
        assert!(
            matches!(&e, UriError::UnknownParameter { key, .. } if key == "speed"),
            "{e}"
        );
        let e = GyroUri::parse("ascii:/dev/x?axis=x").unwrap_err();
        assert!(
            matches!(&e, UriError::UnknownParameter { key, .. } if key == "axis"),
            "{e}"
        );
        assert!(matches!(
            GyroUri::parse("kvh1750:"),
            Err(UriError::MissingPath { .. })
        ));
        assert!(
            matches!(GyroUri::parse("stim300:/dev/x"), Err(UriError::UnknownScheme { scheme, .. }) if scheme == "stim300")
        );
        assert!(matches!(
            GyroUri::parse("dsp3000:/dev/x?unit=rpm"),
            Err(UriError::BadParameter { key, .. }) if key == "unit"
        ));
        assert!(matches!(
            GyroUri::parse("dsp3000:/dev/x?mode=angle"),
            Err(UriError::BadParameter { key, .. }) if key == "mode"
        ));
        assert!(matches!(
            GyroUri::parse("ascii:/dev/x?rate_hz=0"),
            Err(UriError::BadParameter { key, .. }) if key == "rate_hz"
        ));
        assert!(matches!(
            GyroUri::parse("kvh1750:/dev/x?baud=fast"),
            Err(UriError::BadParameter { key, .. }) if key == "baud"
        ));
    }

    #[test]
    fn tables() {
        assert_eq!(TableUri::parse("sim").unwrap(), TableUri::Sim);
        assert_eq!(TableUri::parse("manual").unwrap(), TableUri::Manual);
        assert_eq!(
            TableUri::parse("grbl:/dev/ttyACM0").unwrap(),
            TableUri::Grbl {
                path: "/dev/ttyACM0".into(),
                baud: 115_200
            }
        );
        assert!(matches!(
            TableUri::parse("grbl:"),
            Err(UriError::MissingPath { .. })
        ));
        assert!(matches!(
            TableUri::parse("apt:/dev/x"),
            Err(UriError::UnknownScheme { .. })
        ));
        assert!(matches!(
            TableUri::parse("grbl:/dev/x?axis=z"),
            Err(UriError::UnknownParameter { .. })
        ));
    }

    #[test]
    fn nmea_outputs() {
        assert_eq!(
            NmeaUri::parse("udp://127.0.0.1:10110").unwrap(),
            NmeaUri::Udp {
                host: "127.0.0.1".into(),
                port: 10110
            }
        );
        assert_eq!(
            NmeaUri::parse("tcp-listen://[::1]:0").unwrap(),
            NmeaUri::TcpListen {
                host: "::1".into(),
                port: 0
            }
        );
        assert_eq!(
            NmeaUri::parse("serial:/dev/ttyS0?baud=38400").unwrap(),
            NmeaUri::Serial {
                path: "/dev/ttyS0".into(),
                baud: 38_400
            }
        );
        assert_eq!(
            NmeaUri::parse("serial:/dev/ttyS0").unwrap(),
            NmeaUri::Serial {
                path: "/dev/ttyS0".into(),
                baud: 4800
            }
        );
        assert!(matches!(
            NmeaUri::parse("udp://nohost"),
            Err(UriError::BadAddress { .. })
        ));
        assert!(matches!(
            NmeaUri::parse("http://x:1"),
            Err(UriError::UnknownScheme { .. })
        ));
    }
}
