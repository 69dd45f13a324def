//! The byte link to the autopilot: UDP or a serial port, addressed in the `mavlink` crate's
//! syntax (`udpin:HOST:PORT`, `udpout:HOST:PORT`, `udpbcast:HOST:PORT`, `serial:DEVICE:BAUD`).
//!
//! The bridge reads raw bytes (so that [`crate::framing::Parser`] can count CRC failures and
//! unknown messages, which the crate's own readers drop silently) and writes frames encoded by the
//! crate. `udpin` listens and answers the address the autopilot's HEARTBEAT came from (PX4 SITL
//! sends from its port 14580 to 14540); `udpout` sends to a fixed address.

use std::io::{self, Read, Write};
use std::net::{SocketAddr, ToSocketAddrs, UdpSocket};
use std::sync::{Arc, Mutex};
use std::time::Duration;

/// A parsed `--mavlink` address.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Address {
    UdpIn(String),
    UdpOut(String),
    UdpBroadcast(String),
    Serial { device: String, baud: u32 },
}

impl Address {
    pub fn parse(s: &str) -> Result<Self, String> {
        let (kind, rest) = s.split_once(':').ok_or_else(|| format!("{s:?}: expected KIND:ADDRESS (udpin, udpout, udpbcast, serial)"))?;
        match kind {
            "udpin" => Ok(Address::UdpIn(rest.into())),
            "udpout" => Ok(Address::UdpOut(rest.into())),
            "udpbcast" => Ok(Address::UdpBroadcast(rest.into())),
            "serial" => {
                let (device, baud) = rest.rsplit_once(':').ok_or_else(|| format!("{s:?}: expected serial:DEVICE:BAUD"))?;
                let baud = baud.parse().map_err(|_| format!("{s:?}: bad baud rate {baud:?}"))?;
                Ok(Address::Serial { device: device.into(), baud })
            }
            _ => Err(format!("{s:?}: unknown link kind {kind:?} (udpin, udpout, udpbcast, serial)")),
        }
    }
}

/// Where received bytes came from (UDP) — the autopilot's address is learnt from it.
pub type Source = Option<SocketAddr>;

/// The receiving half (one thread).
pub enum LinkRx {
    Udp(UdpSocket),
    Serial(Box<dyn serialport::SerialPort>),
}

/// The sending half (shared; every write is one frame).
#[derive(Clone)]
pub struct LinkTx {
    inner: Arc<TxInner>,
}

enum TxInner {
    Udp { socket: UdpSocket, peer: Mutex<Option<SocketAddr>> },
    Serial(Mutex<Box<dyn serialport::SerialPort>>),
}

/// Opens the link; `read_timeout` bounds each [`LinkRx::recv`].
pub fn open(address: &Address, read_timeout: Duration) -> io::Result<(LinkRx, LinkTx)> {
    let resolve = |a: &str| -> io::Result<SocketAddr> {
        a.to_socket_addrs()?.next().ok_or_else(|| io::Error::new(io::ErrorKind::AddrNotAvailable, format!("{a}: no address")))
    };
    match address {
        Address::UdpIn(a) => {
            let socket = UdpSocket::bind(resolve(a)?)?;
            socket.set_read_timeout(Some(read_timeout))?;
            let tx = TxInner::Udp { socket: socket.try_clone()?, peer: Mutex::new(None) };
            Ok((LinkRx::Udp(socket), LinkTx { inner: Arc::new(tx) }))
        }
        Address::UdpOut(a) | Address::UdpBroadcast(a) => {
            let socket = UdpSocket::bind("0.0.0.0:0")?;
            socket.set_broadcast(matches!(address, Address::UdpBroadcast(_)))?;
            socket.set_read_timeout(Some(read_timeout))?;
            let tx = TxInner::Udp { socket: socket.try_clone()?, peer: Mutex::new(Some(resolve(a)?)) };
            Ok((LinkRx::Udp(socket), LinkTx { inner: Arc::new(tx) }))
        }
        Address::Serial { device, baud } => {
            let port = serialport::new(device, *baud).timeout(read_timeout).open().map_err(io::Error::other)?;
            let writer = port.try_clone().map_err(io::Error::other)?;
            Ok((LinkRx::Serial(port), LinkTx { inner: Arc::new(TxInner::Serial(Mutex::new(writer))) }))
        }
    }
}

impl LinkRx {
    /// Reads what arrived (one datagram for UDP); `Ok(0)` on a timeout.
    pub fn recv(&mut self, buf: &mut [u8]) -> io::Result<(usize, Source)> {
        let r = match self {
            LinkRx::Udp(s) => s.recv_from(buf).map(|(n, a)| (n, Some(a))),
            LinkRx::Serial(p) => p.read(buf).map(|n| (n, None)),
        };
        match r {
            Err(e) if matches!(e.kind(), io::ErrorKind::WouldBlock | io::ErrorKind::TimedOut | io::ErrorKind::Interrupted) => Ok((0, None)),
            r => r,
        }
    }

    /// True for datagram links (a frame never spans two reads).
    pub fn is_datagram(&self) -> bool {
        matches!(self, LinkRx::Udp(_))
    }
}

impl LinkTx {
    /// For `udpin`: answer `peer` from now on (the autopilot's address).
    pub fn set_peer(&self, peer: SocketAddr) {
        if let TxInner::Udp { peer: p, .. } = &*self.inner {
            *p.lock().unwrap_or_else(|e| e.into_inner()) = Some(peer);
        }
    }

    /// True once there is somewhere to send to.
    pub fn has_peer(&self) -> bool {
        match &*self.inner {
            TxInner::Udp { peer, .. } => peer.lock().unwrap_or_else(|e| e.into_inner()).is_some(),
            TxInner::Serial(_) => true,
        }
    }

    /// Sends one encoded frame; without a peer yet, nothing is sent (`Ok(false)`).
    pub fn send(&self, frame: &[u8]) -> io::Result<bool> {
        match &*self.inner {
            TxInner::Udp { socket, peer } => {
                let Some(to) = *peer.lock().unwrap_or_else(|e| e.into_inner()) else { return Ok(false) };
                socket.send_to(frame, to)?;
                Ok(true)
            }
            TxInner::Serial(port) => {
                port.lock().unwrap_or_else(|e| e.into_inner()).write_all(frame)?;
                Ok(true)
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn addresses_parse_like_the_mavlink_crate() {
        assert_eq!(Address::parse("udpin:0.0.0.0:14540"), Ok(Address::UdpIn("0.0.0.0:14540".into())));
        assert_eq!(Address::parse("udpout:127.0.0.1:14580"), Ok(Address::UdpOut("127.0.0.1:14580".into())));
        assert_eq!(Address::parse("serial:/dev/ttyACM0:921600"), Ok(Address::Serial { device: "/dev/ttyACM0".into(), baud: 921600 }));
        assert!(Address::parse("tcp:1.2.3.4:5").is_err());
        assert!(Address::parse("serial:/dev/ttyUSB0").is_err());
    }
}
