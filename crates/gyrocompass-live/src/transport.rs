//! Byte streams to devices: serial ports (and pseudo-terminals) configured with termios, and
//! TCP clients. Both read with a timeout and tell a timeout from a closed stream.
//!
//! # Why `nix` termios and not the `serialport` crate
//! The emulators need `openpty` anyway, which only `nix` (among the crates the field trusts)
//! offers without `unsafe` here; with `nix` in the build, termios is a dozen lines: raw mode,
//! the baud rate, `CLOCAL | CREAD`, and `poll(2)` for the read timeout, which also reports a
//! hang-up (a USB adapter pulled out, the far side of a pty closed) as such. `serialport`
//! would add a second termios layer, and its Linux build wants `libudev` for port enumeration,
//! which the instrument does not need (the user names the device).

use std::fs::{File, OpenOptions};
use std::io::{self, Read, Write};
use std::net::TcpStream;
use std::os::fd::AsFd;
use std::os::unix::fs::OpenOptionsExt;
use std::path::{Path, PathBuf};
use std::time::Duration;

use nix::fcntl::{fcntl, FcntlArg, OFlag};
use nix::poll::{poll, PollFd, PollFlags, PollTimeout};
use nix::sys::termios::{self, BaudRate, ControlFlags, SetArg, SpecialCharacterIndices};

/// What a read with a timeout gives.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ReadOutcome {
    /// This many bytes were read into the buffer (≥ 1).
    Data(usize),
    /// Nothing arrived within the timeout.
    Timeout,
    /// The stream is closed (EOF or hang-up).
    Closed,
}

/// A bidirectional byte stream to a device.
pub trait ByteStream: Send {
    /// Reads what is available, waiting at most `timeout`.
    ///
    /// # Errors
    /// An I/O error of the device (a pulled USB adapter gives `EIO` on Linux).
    fn read_timeout(&mut self, buf: &mut [u8], timeout: Duration) -> io::Result<ReadOutcome>;
    /// Writes all of `bytes`.
    ///
    /// # Errors
    /// An I/O error of the device.
    fn write_all_bytes(&mut self, bytes: &[u8]) -> io::Result<()>;
    /// A name for messages and the journal (`/dev/ttyUSB0`, `tcp://host:port`).
    fn name(&self) -> &str;
}

/// An error opening a device.
#[derive(Debug, thiserror::Error)]
pub enum OpenError {
    /// The device could not be opened.
    #[error("{path}: cannot open: {source}")]
    Open {
        /// The device path.
        path: PathBuf,
        /// The cause.
        source: io::Error,
    },
    /// The device is not a terminal, or termios refused the settings.
    #[error("{path}: cannot configure the serial line ({what}): {source}")]
    Termios {
        /// The device path.
        path: PathBuf,
        /// Which setting.
        what: &'static str,
        /// The cause.
        source: nix::Error,
    },
    /// The baud rate is not one termios offers.
    #[error("{path}: baud rate {baud} is not supported by termios (use a standard rate such as 9600, 38400, 115200, 460800 or 921600)")]
    Baud {
        /// The device path.
        path: PathBuf,
        /// The rate asked for.
        baud: u32,
    },
    /// A TCP connection failed.
    #[error("tcp://{host}:{port}: cannot connect: {source}")]
    Connect {
        /// Host.
        host: String,
        /// Port.
        port: u16,
        /// The cause.
        source: io::Error,
    },
}

/// The termios constant for a baud rate.
pub fn baud_rate(baud: u32) -> Option<BaudRate> {
    Some(match baud {
        50 => BaudRate::B50,
        75 => BaudRate::B75,
        110 => BaudRate::B110,
        134 => BaudRate::B134,
        150 => BaudRate::B150,
        200 => BaudRate::B200,
        300 => BaudRate::B300,
        600 => BaudRate::B600,
        1200 => BaudRate::B1200,
        1800 => BaudRate::B1800,
        2400 => BaudRate::B2400,
        4800 => BaudRate::B4800,
        9600 => BaudRate::B9600,
        19_200 => BaudRate::B19200,
        38_400 => BaudRate::B38400,
        57_600 => BaudRate::B57600,
        115_200 => BaudRate::B115200,
        230_400 => BaudRate::B230400,
        460_800 => BaudRate::B460800,
        500_000 => BaudRate::B500000,
        576_000 => BaudRate::B576000,
        921_600 => BaudRate::B921600,
        1_000_000 => BaudRate::B1000000,
        1_152_000 => BaudRate::B1152000,
        1_500_000 => BaudRate::B1500000,
        2_000_000 => BaudRate::B2000000,
        2_500_000 => BaudRate::B2500000,
        3_000_000 => BaudRate::B3000000,
        3_500_000 => BaudRate::B3500000,
        4_000_000 => BaudRate::B4000000,
        _ => return None,
    })
}

/// A serial device in raw mode, 8N1, no flow control.
#[derive(Debug)]
pub struct SerialPort {
    file: File,
    name: String,
}

impl SerialPort {
    /// Opens `path` at `baud`: raw mode (no echo, no line editing, no CR/LF translation),
    /// 8 data bits, no parity, one stop bit, `CLOCAL` (ignore modem lines) and `CREAD`.
    ///
    /// # Errors
    /// [`OpenError`] naming the device and what failed.
    pub fn open(path: &Path, baud: u32) -> Result<Self, OpenError> {
        let rate = baud_rate(baud).ok_or_else(|| OpenError::Baud {
            path: path.to_path_buf(),
            baud,
        })?;
        // O_NONBLOCK so that opening does not wait for carrier; cleared once CLOCAL is set.
        let file = OpenOptions::new()
            .read(true)
            .write(true)
            .custom_flags((OFlag::O_NOCTTY | OFlag::O_NONBLOCK).bits())
            .open(path)
            .map_err(|source| OpenError::Open {
                path: path.to_path_buf(),
                source,
            })?;
        let termios_err = |what| {
            let path = path.to_path_buf();
            move |source| OpenError::Termios { path, what, source }
        };
        let mut t = termios::tcgetattr(file.as_fd()).map_err(termios_err("tcgetattr"))?;
        termios::cfmakeraw(&mut t);
        termios::cfsetspeed(&mut t, rate).map_err(termios_err("baud rate"))?;
        t.control_flags |= ControlFlags::CLOCAL | ControlFlags::CREAD;
        t.control_flags &= !(ControlFlags::CSTOPB | ControlFlags::PARENB | ControlFlags::CRTSCTS);
        t.control_chars[SpecialCharacterIndices::VMIN as usize] = 1;
        t.control_chars[SpecialCharacterIndices::VTIME as usize] = 0;
        termios::tcsetattr(file.as_fd(), SetArg::TCSANOW, &t).map_err(termios_err("tcsetattr"))?;
        fcntl(file.as_fd(), FcntlArg::F_SETFL(OFlag::empty()))
            .map_err(termios_err("blocking mode"))?;
        Ok(Self {
            file,
            name: path.display().to_string(),
        })
    }
}

/// Waits up to `timeout` for `fd` to be readable: `Some(true)` readable, `Some(false)` hung up
/// with nothing left, `None` timeout.
fn wait_readable(fd: std::os::fd::BorrowedFd<'_>, timeout: Duration) -> io::Result<Option<bool>> {
    let ms = timeout.as_millis().min(60_000) as u16;
    let mut fds = [PollFd::new(fd, PollFlags::POLLIN)];
    let n = match poll(&mut fds, PollTimeout::from(ms)) {
        Ok(n) => n,
        Err(nix::Error::EINTR) => return Ok(None),
        Err(e) => return Err(io::Error::from(e)),
    };
    if n == 0 {
        return Ok(None);
    }
    let revents = fds[0].revents().unwrap_or(PollFlags::empty());
    if revents.contains(PollFlags::POLLIN) {
        Ok(Some(true))
    } else if revents.intersects(PollFlags::POLLHUP | PollFlags::POLLERR | PollFlags::POLLNVAL) {
        Ok(Some(false))
    } else {
        Ok(None)
    }
}

/// Reads from a file descriptor after `poll` said it is ready (shared by the serial port and
/// the emulators' pty masters).
pub(crate) fn read_fd_timeout(
    file: &mut File,
    buf: &mut [u8],
    timeout: Duration,
) -> io::Result<ReadOutcome> {
    match wait_readable(file.as_fd(), timeout)? {
        None => Ok(ReadOutcome::Timeout),
        Some(false) => Ok(ReadOutcome::Closed),
        Some(true) => match file.read(buf) {
            Ok(0) => Ok(ReadOutcome::Closed),
            Ok(n) => Ok(ReadOutcome::Data(n)),
            Err(e)
                if e.kind() == io::ErrorKind::Interrupted
                    || e.kind() == io::ErrorKind::WouldBlock =>
            {
                Ok(ReadOutcome::Timeout)
            }
            Err(e) => Err(e),
        },
    }
}

impl ByteStream for SerialPort {
    fn read_timeout(&mut self, buf: &mut [u8], timeout: Duration) -> io::Result<ReadOutcome> {
        read_fd_timeout(&mut self.file, buf, timeout)
    }

    fn write_all_bytes(&mut self, bytes: &[u8]) -> io::Result<()> {
        self.file.write_all(bytes)?;
        self.file.flush()
    }

    fn name(&self) -> &str {
        &self.name
    }
}

/// A TCP client (a serial-to-Ethernet converter, or a gyro server).
#[derive(Debug)]
pub struct TcpClient {
    stream: TcpStream,
    name: String,
}

impl TcpClient {
    /// Connects to `host:port` within `timeout`.
    ///
    /// # Errors
    /// [`OpenError::Connect`].
    pub fn connect(host: &str, port: u16, timeout: Duration) -> Result<Self, OpenError> {
        use std::net::ToSocketAddrs;
        let err = |source| OpenError::Connect {
            host: host.to_string(),
            port,
            source,
        };
        let mut last = io::Error::new(io::ErrorKind::NotFound, "the host has no address");
        for addr in (host, port).to_socket_addrs().map_err(err)? {
            match TcpStream::connect_timeout(&addr, timeout) {
                Ok(stream) => {
                    stream.set_nodelay(true).map_err(err)?;
                    return Ok(Self {
                        stream,
                        name: format!("tcp://{host}:{port}"),
                    });
                }
                Err(e) => last = e,
            }
        }
        Err(err(last))
    }
}

impl ByteStream for TcpClient {
    fn read_timeout(&mut self, buf: &mut [u8], timeout: Duration) -> io::Result<ReadOutcome> {
        self.stream
            .set_read_timeout(Some(timeout.max(Duration::from_millis(1))))?;
        match self.stream.read(buf) {
            Ok(0) => Ok(ReadOutcome::Closed),
            Ok(n) => Ok(ReadOutcome::Data(n)),
            Err(e)
                if matches!(
                    e.kind(),
                    io::ErrorKind::WouldBlock
                        | io::ErrorKind::TimedOut
                        | io::ErrorKind::Interrupted
                ) =>
            {
                Ok(ReadOutcome::Timeout)
            }
            Err(e) => Err(e),
        }
    }

    fn write_all_bytes(&mut self, bytes: &[u8]) -> io::Result<()> {
        self.stream.write_all(bytes)
    }

    fn name(&self) -> &str {
        &self.name
    }
}

/// Opens a [`crate::uri::Link`].
///
/// # Errors
/// [`OpenError`].
pub fn open_link(
    link: &crate::uri::Link,
    connect_timeout: Duration,
) -> Result<Box<dyn ByteStream>, OpenError> {
    Ok(match link {
        crate::uri::Link::Serial { path, baud } => Box::new(SerialPort::open(path, *baud)?),
        crate::uri::Link::Tcp { host, port } => {
            Box::new(TcpClient::connect(host, *port, connect_timeout)?)
        }
    })
}

/// Exponential back-off for reopening a device: `initial_s`, doubling, at most `max_s`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Backoff {
    /// First delay, s.
    pub initial_s: f64,
    /// Longest delay, s.
    pub max_s: f64,
    next_s: f64,
}

impl Backoff {
    /// 0.1 s doubling to 5 s: a replugged USB adapter is found within a few seconds without
    /// flooding the system with open attempts.
    pub fn standard() -> Self {
        Self::new(0.1, 5.0)
    }

    /// A back-off from `initial_s` to `max_s`.
    pub fn new(initial_s: f64, max_s: f64) -> Self {
        Self {
            initial_s,
            max_s,
            next_s: initial_s,
        }
    }

    /// The delay before the next attempt (and doubles the one after).
    pub fn next_delay_s(&mut self) -> f64 {
        let d = self.next_s;
        self.next_s = (self.next_s * 2.0).min(self.max_s);
        d
    }

    /// Back to the first delay (after a success).
    pub fn reset(&mut self) {
        self.next_s = self.initial_s;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn backoff_doubles_to_its_ceiling() {
        let mut b = Backoff::new(0.1, 1.0);
        let d: Vec<f64> = (0..6).map(|_| b.next_delay_s()).collect();
        assert_eq!(d, vec![0.1, 0.2, 0.4, 0.8, 1.0, 1.0]);
        b.reset();
        assert_eq!(b.next_delay_s(), 0.1);
    }

    #[test]
    fn standard_rates_map_and_odd_ones_do_not() {
        assert_eq!(baud_rate(921_600), Some(BaudRate::B921600));
        assert_eq!(baud_rate(38_400), Some(BaudRate::B38400));
        assert_eq!(baud_rate(12_345), None);
    }

    #[test]
    fn opening_a_missing_device_names_it() {
        let e = SerialPort::open(Path::new("/dev/does-not-exist-gyro"), 9600).unwrap_err();
        assert!(e.to_string().contains("/dev/does-not-exist-gyro"), "{e}");
        let e = SerialPort::open(Path::new("/dev/null"), 12_345).unwrap_err();
        assert!(matches!(e, OpenError::Baud { baud: 12_345, .. }));
        // /dev/null is not a terminal: termios says so.
        let e = SerialPort::open(Path::new("/dev/null"), 9600).unwrap_err();
        assert!(matches!(e, OpenError::Termios { .. }), "{e}");
    }
}
