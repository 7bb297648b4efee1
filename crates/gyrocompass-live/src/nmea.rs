//! NMEA 0183 heading output: `$HEHDT,x.x,T*hh` (true heading) and `$HETHS,x.x,A*hh` (true
//! heading and status). The status is `A` (autonomous) once a cycle has produced an azimuth and
//! `V` (not valid) before the first cycle and when the last result is older than two cycles.
//! The checksum is the XOR of every character between `$` and `*`, as two uppercase hex digits;
//! sentences end in CR LF. Publishers: UDP datagrams, a TCP server for any number of clients,
//! and a serial port.
//!
//! # References
//! NMEA 0183 v4.10, sentences HDT and THS (talker HE: north-seeking gyro).

use std::io::{self, Write};
use std::net::{TcpListener, TcpStream, UdpSocket};
use std::sync::{Arc, Mutex};

use crate::transport::{ByteStream, SerialPort};
use crate::uri::NmeaUri;

/// The checksum of a sentence body (the characters between `$` and `*`).
pub fn checksum(body: &str) -> u8 {
    body.bytes().fold(0, |acc, b| acc ^ b)
}

/// Wraps a body as `$body*hh\r\n`.
pub fn sentence(body: &str) -> String {
    format!("${body}*{:02X}\r\n", checksum(body))
}

/// `$HEHDT,x.x,T*hh`: true heading, degrees in [0, 360), one decimal.
pub fn hdt(heading_deg: f64) -> String {
    sentence(&format!("HEHDT,{:.1},T", wrap_tenths(heading_deg)))
}

/// `$HETHS,x.x,M*hh`: true heading and mode (`A` valid, `V` not valid).
pub fn ths(heading_deg: f64, valid: bool) -> String {
    let mode = if valid { 'A' } else { 'V' };
    sentence(&format!("HETHS,{:.1},{mode}", wrap_tenths(heading_deg)))
}

/// Rounds to tenths and wraps into [0, 360) after rounding, so 359.96 prints 0.0, not 360.0.
fn wrap_tenths(deg: f64) -> f64 {
    let t = (deg * 10.0).round().rem_euclid(3600.0);
    if t.is_finite() {
        t / 10.0
    } else {
        0.0
    }
}

/// Whether a heading is fresh: the last result exists and is no older than two cycles.
pub fn heading_valid(age_s: Option<f64>, cycle_s: f64) -> bool {
    age_s.is_some_and(|a| a <= 2.0 * cycle_s)
}

/// A sink for sentences.
pub trait Publisher: Send {
    /// Sends one sentence.
    ///
    /// # Errors
    /// The output failed (a TCP server never fails: it drops clients that went away).
    fn publish(&mut self, sentence: &str) -> io::Result<()>;
}

/// UDP datagrams to one address.
#[derive(Debug)]
pub struct UdpPublisher {
    socket: UdpSocket,
    target: String,
}

impl UdpPublisher {
    /// A publisher to `host:port`.
    ///
    /// # Errors
    /// No local socket.
    pub fn new(host: &str, port: u16) -> io::Result<Self> {
        let bind = if host.contains(':') {
            "[::]:0"
        } else {
            "0.0.0.0:0"
        };
        Ok(Self {
            socket: UdpSocket::bind(bind)?,
            target: if host.contains(':') {
                format!("[{host}]:{port}")
            } else {
                format!("{host}:{port}")
            },
        })
    }
}

impl Publisher for UdpPublisher {
    fn publish(&mut self, sentence: &str) -> io::Result<()> {
        self.socket
            .send_to(sentence.as_bytes(), &self.target)
            .map(|_| ())
    }
}

/// A TCP server: every sentence goes to every connected client.
#[derive(Debug)]
pub struct TcpPublisher {
    clients: Arc<Mutex<Vec<TcpStream>>>,
    /// The bound address (useful with port 0).
    pub local_addr: std::net::SocketAddr,
}

impl TcpPublisher {
    /// Listens on `host:port` and accepts clients on a thread.
    ///
    /// # Errors
    /// The address cannot be bound.
    pub fn bind(host: &str, port: u16) -> io::Result<Self> {
        let listener = TcpListener::bind((host, port))?;
        let local_addr = listener.local_addr()?;
        let clients = Arc::new(Mutex::new(Vec::new()));
        let c = clients.clone();
        std::thread::spawn(move || {
            for stream in listener.incoming().flatten() {
                let _ = stream.set_nodelay(true);
                let _ = stream.set_write_timeout(Some(std::time::Duration::from_millis(200)));
                c.lock().unwrap_or_else(|e| e.into_inner()).push(stream);
            }
        });
        Ok(Self {
            clients,
            local_addr,
        })
    }

    /// Connected clients.
    pub fn client_count(&self) -> usize {
        self.clients.lock().unwrap_or_else(|e| e.into_inner()).len()
    }
}

impl Publisher for TcpPublisher {
    fn publish(&mut self, sentence: &str) -> io::Result<()> {
        let mut clients = self.clients.lock().unwrap_or_else(|e| e.into_inner());
        clients.retain_mut(|c| c.write_all(sentence.as_bytes()).is_ok());
        Ok(())
    }
}

/// A serial port.
#[derive(Debug)]
pub struct SerialPublisher(SerialPort);

impl Publisher for SerialPublisher {
    fn publish(&mut self, sentence: &str) -> io::Result<()> {
        self.0.write_all_bytes(sentence.as_bytes())
    }
}

/// Opens the publisher for a `--nmea` URI.
///
/// # Errors
/// The socket or port cannot be opened.
pub fn open(uri: &NmeaUri) -> io::Result<Box<dyn Publisher>> {
    Ok(match uri {
        NmeaUri::Udp { host, port } => Box::new(UdpPublisher::new(host, *port)?),
        NmeaUri::TcpListen { host, port } => Box::new(TcpPublisher::bind(host, *port)?),
        NmeaUri::Serial { path, baud } => Box::new(SerialPublisher(
            SerialPort::open(path, *baud).map_err(|e| io::Error::other(e.to_string()))?,
        )),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn checksums_of_published_sentences() {
        // The classic published examples (the GGA and RMC sentences of NMEA 0183 tutorials).
        assert_eq!(
            checksum("GPGGA,123519,4807.038,N,01131.000,E,1,08,0.9,545.4,M,46.9,M,,"),
            0x47
        );
        assert_eq!(
            checksum("GPRMC,123519,A,4807.038,N,01131.000,E,022.4,084.4,230394,003.1,W"),
            0x6A
        );
    }

    #[test]
    fn sentences_as_the_standard_writes_them() {
        assert_eq!(
            hdt(274.07),
            format!("$HEHDT,274.1,T*{:02X}\r\n", checksum("HEHDT,274.1,T"))
        );
        assert!(ths(18.887, true).starts_with("$HETHS,18.9,A*"));
        assert!(ths(18.887, false).starts_with("$HETHS,18.9,V*"));
        assert!(hdt(359.97).starts_with("$HEHDT,0.0,T*"));
        assert!(hdt(-0.5).starts_with("$HEHDT,359.5,T*"));
        let s = hdt(12.0);
        assert!(s.ends_with("\r\n"));
        let hh = &s[s.len() - 4..s.len() - 2];
        assert_eq!(hh, hh.to_uppercase());
    }

    #[test]
    fn validity_follows_the_age_rule() {
        assert!(!heading_valid(None, 1000.0));
        assert!(heading_valid(Some(1500.0), 1000.0));
        assert!(!heading_valid(Some(2001.0), 1000.0));
    }

    #[test]
    fn tcp_server_serves_several_clients() {
        use std::io::{BufRead, BufReader};
        let mut p = TcpPublisher::bind("127.0.0.1", 0).unwrap();
        let a = TcpStream::connect(p.local_addr).unwrap();
        let b = TcpStream::connect(p.local_addr).unwrap();
        for _ in 0..200 {
            if p.client_count() == 2 {
                break;
            }
            std::thread::sleep(std::time::Duration::from_millis(5));
        }
        p.publish(&hdt(10.0)).unwrap();
        for c in [a, b] {
            let mut line = String::new();
            BufReader::new(c).read_line(&mut line).unwrap();
            assert_eq!(line, hdt(10.0));
        }
    }

    #[test]
    fn udp_datagrams() {
        let rx = UdpSocket::bind("127.0.0.1:0").unwrap();
        rx.set_read_timeout(Some(std::time::Duration::from_secs(2)))
            .unwrap();
        let port = rx.local_addr().unwrap().port();
        let mut p = UdpPublisher::new("127.0.0.1", port).unwrap();
        p.publish(&ths(1.0, false)).unwrap();
        let mut buf = [0u8; 128];
        let n = rx.recv(&mut buf).unwrap();
        assert_eq!(&buf[..n], ths(1.0, false).as_bytes());
    }
}
