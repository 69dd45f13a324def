//! The mock's UDP link with injected faults: each datagram, in either direction, is lost with
//! probability `--loss` or delayed by `--delay-ms` plus a uniform `[0, --jitter-ms]` (so jitter
//! can reorder, as a real network may).

use std::collections::BinaryHeap;
use std::io;
use std::net::{SocketAddr, UdpSocket};

/// xorshift64*: a reproducible stream for the faults (`--seed`).
pub struct Rng(u64);

impl Rng {
    pub fn new(seed: u64) -> Self {
        Rng(seed.max(1))
    }

    /// Uniform in [0, 1).
    pub fn uniform(&mut self) -> f64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        (self.0.wrapping_mul(0x2545_F491_4F6C_DD1D) >> 11) as f64 / (1u64 << 53) as f64
    }
}

#[derive(Clone, Copy, Debug)]
pub struct Faults {
    pub loss: f64,
    pub delay_ns: u64,
    pub jitter_ns: u64,
}

struct Queued {
    due_ns: u64,
    order: u64,
    bytes: Vec<u8>,
    addr: SocketAddr,
}

impl PartialEq for Queued {
    fn eq(&self, o: &Self) -> bool {
        (self.due_ns, self.order) == (o.due_ns, o.order)
    }
}
impl Eq for Queued {}
impl PartialOrd for Queued {
    fn partial_cmp(&self, o: &Self) -> Option<std::cmp::Ordering> {
        Some(self.cmp(o))
    }
}
impl Ord for Queued {
    // A min-heap on (due, order).
    fn cmp(&self, o: &Self) -> std::cmp::Ordering {
        (o.due_ns, o.order).cmp(&(self.due_ns, self.order))
    }
}

pub use runtime::run_report::mock_px4::LinkCounters;

pub struct FaultyLink {
    socket: UdpSocket,
    faults: Faults,
    rng: Rng,
    order: u64,
    inbound: BinaryHeap<Queued>,
    outbound: BinaryHeap<Queued>,
    pub counters: LinkCounters,
}

impl FaultyLink {
    pub fn bind(local: &str, faults: Faults, seed: u64) -> io::Result<Self> {
        let socket = UdpSocket::bind(local)?;
        socket.set_nonblocking(true)?;
        Ok(Self {
            socket,
            faults,
            rng: Rng::new(seed),
            order: 0,
            inbound: BinaryHeap::new(),
            outbound: BinaryHeap::new(),
            counters: LinkCounters::default(),
        })
    }

    pub fn local_addr(&self) -> io::Result<SocketAddr> {
        self.socket.local_addr()
    }

    /// `Some(due)` unless the datagram is lost.
    fn fate(&mut self, now: u64) -> Option<u64> {
        if self.faults.loss > 0.0 && self.rng.uniform() < self.faults.loss {
            return None;
        }
        let jitter = if self.faults.jitter_ns > 0 { (self.rng.uniform() * self.faults.jitter_ns as f64) as u64 } else { 0 };
        Some(now + self.faults.delay_ns + jitter)
    }

    /// Queues (or sends at once, without delay) one datagram.
    pub fn send(&mut self, now: u64, bytes: Vec<u8>, addr: SocketAddr) {
        self.counters.datagrams_out += 1;
        let Some(due) = self.fate(now) else {
            self.counters.lost_out += 1;
            return;
        };
        if due <= now {
            if self.socket.send_to(&bytes, addr).is_err() {
                self.counters.send_errors += 1;
            }
            return;
        }
        self.order += 1;
        self.outbound.push(Queued { due_ns: due, order: self.order, bytes, addr });
    }

    /// Reads every datagram waiting on the socket into the inbound queue, sends what is due, and
    /// returns the inbound datagrams that are due.
    pub fn poll(&mut self, now: u64) -> Vec<(Vec<u8>, SocketAddr)> {
        let mut buf = [0u8; 2048];
        while let Ok((n, addr)) = self.socket.recv_from(&mut buf) {
            self.counters.datagrams_in += 1;
            match self.fate(now) {
                Some(due) => {
                    self.order += 1;
                    self.inbound.push(Queued { due_ns: due, order: self.order, bytes: buf[..n].to_vec(), addr });
                }
                None => self.counters.lost_in += 1,
            }
        }
        while self.outbound.peek().is_some_and(|q| q.due_ns <= now) {
            let q = self.outbound.pop().expect("peeked");
            if self.socket.send_to(&q.bytes, q.addr).is_err() {
                self.counters.send_errors += 1;
            }
        }
        let mut due = Vec::new();
        while self.inbound.peek().is_some_and(|q| q.due_ns <= now) {
            let q = self.inbound.pop().expect("peeked");
            due.push((q.bytes, q.addr));
        }
        due
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_rng_is_uniform_enough_for_loss() {
        let mut r = Rng::new(7);
        let n = 100_000;
        let lost = (0..n).filter(|_| r.uniform() < 0.1).count();
        assert!((lost as f64 / n as f64 - 0.1).abs() < 0.005);
    }

    #[test]
    fn delayed_datagrams_arrive_when_due() {
        let faults = Faults { loss: 0.0, delay_ns: 50_000_000, jitter_ns: 0 };
        let mut a = FaultyLink::bind("127.0.0.1:0", faults, 1).unwrap();
        let b = UdpSocket::bind("127.0.0.1:0").unwrap();
        b.set_read_timeout(Some(std::time::Duration::from_millis(200))).unwrap();
        a.send(0, vec![1, 2, 3], b.local_addr().unwrap());
        a.poll(10_000_000);
        b.set_nonblocking(true).unwrap();
        let mut buf = [0u8; 8];
        assert!(b.recv_from(&mut buf).is_err(), "not before its time");
        a.poll(50_000_000);
        b.set_nonblocking(false).unwrap();
        assert_eq!(b.recv_from(&mut buf).unwrap().0, 3);
    }
}
