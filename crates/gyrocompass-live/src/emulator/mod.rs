//! Device emulators on pseudo-terminal pairs, for tests without hardware (and for end-to-end
//! tests of the binary in CI): a KVH DSP-1750 gyro fed by the simulator's signal model with the
//! Earth rate of the emulated table's current pose, and a GRBL 1.1 controller with move times and
//! status reports. The two share the table's [`SharedMotion`], and both run on a [`Clock`], so
//! a paper cycle takes about a second at 1000×.
//!
//! Each emulator makes a pty with `openpty`, puts the slave in raw mode and publishes it under a
//! stable path (a symlink the test chooses), so that closing the pty mid-stream and making a new
//! one looks to the instrument like a cable pulled and plugged back in on the same device path.
//!
//! Fault injection: CRC-corrupted and truncated KVH frames, closing the gyro pty for a while;
//! GRBL `error:N` in reply to the n-th move and `ALARM:N` in the middle of the n-th move.
//!
//! [`SharedMotion`]: crate::table::motion::SharedMotion
//! [`Clock`]: crate::clock::Clock

pub mod grbl;
pub mod kvh;
pub mod signal;

use std::fs::File;
use std::io;
use std::os::fd::{AsFd, OwnedFd};
use std::path::{Path, PathBuf};

use nix::fcntl::{fcntl, FcntlArg, OFlag};
use nix::sys::termios::{self, SetArg};

/// The device side of an emulated serial line: the pty master the emulator reads and writes,
/// and the slave kept open so that the line stays up between the instrument's opens.
#[derive(Debug)]
pub struct Pty {
    /// The master, non-blocking: a write that would block drops bytes, as a UART does when
    /// nobody listens.
    pub master: File,
    _slave: OwnedFd,
    /// The slave's real path (`/dev/pts/N`).
    pub slave_path: PathBuf,
}

impl Pty {
    /// Opens a pty pair, puts the slave in raw mode and points `link` (a symlink, replaced if
    /// present) at the slave.
    ///
    /// # Errors
    /// The system refused a pty, termios, or the symlink.
    pub fn open(link: &Path) -> io::Result<Pty> {
        let pair = nix::pty::openpty(None, None).map_err(io::Error::from)?;
        let mut t = termios::tcgetattr(pair.slave.as_fd()).map_err(io::Error::from)?;
        termios::cfmakeraw(&mut t);
        termios::tcsetattr(pair.slave.as_fd(), SetArg::TCSANOW, &t).map_err(io::Error::from)?;
        let slave_path = nix::unistd::ttyname(pair.slave.as_fd()).map_err(io::Error::from)?;
        fcntl(pair.master.as_fd(), FcntlArg::F_SETFL(OFlag::O_NONBLOCK))
            .map_err(io::Error::from)?;
        match std::fs::remove_file(link) {
            Ok(()) => {}
            Err(e) if e.kind() == io::ErrorKind::NotFound => {}
            Err(e) => return Err(e),
        }
        std::os::unix::fs::symlink(&slave_path, link)?;
        Ok(Pty {
            master: File::from(pair.master),
            _slave: pair.slave,
            slave_path,
        })
    }

    /// Writes `bytes` to the line; bytes the line cannot take now are dropped (returns how many
    /// went out).
    pub fn send(&mut self, bytes: &[u8]) -> usize {
        use std::io::Write;
        let mut sent = 0;
        while sent < bytes.len() {
            match self.master.write(&bytes[sent..]) {
                Ok(0) => break,
                Ok(n) => sent += n,
                Err(e) if e.kind() == io::ErrorKind::Interrupted => {}
                Err(_) => break,
            }
        }
        sent
    }
}
