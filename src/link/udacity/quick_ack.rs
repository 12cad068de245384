//! A server socket that acknowledges what it reads at once, for clients that leave Nagle's
//! algorithm on.
//!
//! The Unity simulator's websocket client (websocket-sharp) does not set `TCP_NODELAY` and
//! writes a telemetry message as 1016-byte fragments, one write each. Under Nagle's algorithm
//! each fragment after the first waits until the one before is acknowledged, and a Linux
//! receiver delays that acknowledgement (up to 40 ms) hoping to piggyback it on a reply, which
//! the server only sends once the whole message is in. Every message would stall. Linux's
//! `TCP_QUICKACK` sends the pending acknowledgement now and acknowledges the next segments at
//! once; the kernel drops back to delaying them on its own, so it is set again after every
//! read. Elsewhere the stream is passed through unchanged (macOS has no such option; Windows'
//! per-socket ACK frequency needs an ioctl this server does not make).

use std::io::{Read, Write};
use std::net::TcpStream;

/// A TCP stream that re-arms quick acknowledgements after every read.
#[derive(Debug)]
pub struct QuickAckStream {
    stream: TcpStream,
}

impl QuickAckStream {
    /// Wraps `stream` and arms quick acknowledgements.
    pub fn new(stream: TcpStream) -> Self {
        rearm(&stream);
        Self { stream }
    }

    /// The socket, for its settings (timeouts).
    pub fn get_ref(&self) -> &TcpStream {
        &self.stream
    }
}

#[cfg(any(target_os = "linux", target_os = "android"))]
fn rearm(stream: &TcpStream) {
    // A failure only costs latency, never data: the stream works the same without it.
    let _ = rustix::net::sockopt::set_tcp_quickack(stream, true);
}

#[cfg(not(any(target_os = "linux", target_os = "android")))]
fn rearm(_stream: &TcpStream) {}

impl Read for QuickAckStream {
    fn read(&mut self, buf: &mut [u8]) -> std::io::Result<usize> {
        let n = self.stream.read(buf)?;
        rearm(&self.stream);
        Ok(n)
    }
}

impl Write for QuickAckStream {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        self.stream.write(buf)
    }

    fn flush(&mut self) -> std::io::Result<()> {
        self.stream.flush()
    }
}
