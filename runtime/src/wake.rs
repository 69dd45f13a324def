//! Wakes the IPC thread's `WaitSet` from the solver thread without an iceoryx2 port: one end of a
//! Unix socket pair is attached to the `WaitSet` (it is a file descriptor, which is all the
//! `WaitSet` multiplexes), the solver thread writes a byte to the other end after each result.

use std::io::{Read, Write};
use std::os::fd::AsRawFd;
use std::os::unix::net::UnixStream;

use iceoryx2::prelude::{FileDescriptor, FileDescriptorBased, SynchronousMultiplexing};

/// The solver thread's end (`Send`).
pub struct WakeSender(UnixStream);

/// The IPC thread's end; attach it with `WaitSet::attach_notification`.
#[derive(Debug)]
pub struct WakeReceiver {
    stream: UnixStream,
    fd: FileDescriptor,
}

pub fn wake_pair() -> std::io::Result<(WakeSender, WakeReceiver)> {
    let (a, b) = UnixStream::pair()?;
    a.set_nonblocking(true)?;
    b.set_nonblocking(true)?;
    // Non-owning: the stream closes the descriptor.
    let fd = FileDescriptor::non_owning_new(b.as_raw_fd()).ok_or_else(|| std::io::Error::other("socket pair descriptor rejected"))?;
    Ok((WakeSender(a), WakeReceiver { stream: b, fd }))
}

impl WakeSender {
    /// Never blocks: a full socket buffer already means "wake up".
    pub fn wake(&mut self) {
        let _ = self.0.write(&[1]);
    }
}

impl WakeReceiver {
    /// Consumes pending wake-ups so the `WaitSet` does not fire again for them.
    pub fn drain(&self) {
        let mut buf = [0u8; 64];
        while let Ok(n) = (&self.stream).read(&mut buf) {
            if n < buf.len() {
                break;
            }
        }
    }
}

impl FileDescriptorBased for WakeReceiver {
    fn file_descriptor(&self) -> &FileDescriptor {
        &self.fd
    }
}

impl SynchronousMultiplexing for WakeReceiver {}
