//! Listening on an LCM `udpm://` URL from a thread of its own: whole-message datagrams
//! ([`super::udpm::short_message`]) on the channels asked for are queued for the tick
//! loop, which takes them without waiting; a full queue drops them (counted).
//! Fragmented messages are left out: what botlab listens to (paths, goals, mode
//! switches, velocity commands) is a few hundred bytes at most.
//!
//! The socket shares the port with the host's other LCM programs (SO_REUSEADDR, as LCM
//! sets it), joins the group, and asks for a 2 MiB receive buffer. Datagrams sent from
//! `own_port` (this process's publisher) are not taken for someone else's.

use std::net::{Ipv4Addr, SocketAddrV4, UdpSocket};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::time::Duration;

use crossbeam_channel::{Receiver, bounded};
use socket2::{Domain, Protocol, Socket, Type};

use super::udpm::{UdpmUrl, short_message};

/// Messages queued for the tick loop before more are dropped.
const QUEUE_MESSAGES: usize = 256;

/// One message received.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Received {
    /// Its channel.
    pub channel: String,
    /// Its payload (fingerprint first).
    pub payload: Vec<u8>,
}

/// The receiver's figures.
#[derive(Debug, Default)]
pub struct ReceiveCounters {
    /// Messages queued.
    pub messages: AtomicU64,
    /// Messages dropped because the queue was full.
    pub dropped: AtomicU64,
    /// Fragmented messages left out.
    pub fragmented: AtomicU64,
}

/// A listener on one `udpm://` URL.
#[derive(Debug)]
pub struct UdpmReceiver {
    messages: Receiver<Received>,
    counters: Arc<ReceiveCounters>,
    stop: Arc<AtomicBool>,
}

impl UdpmReceiver {
    /// Listens on `url` for `channels`, ignoring datagrams sent from `own_port`.
    pub fn open(url: &UdpmUrl, channels: &[&str], own_port: Option<u16>) -> std::io::Result<Self> {
        let socket = Socket::new(Domain::IPV4, Type::DGRAM, Some(Protocol::UDP))?;
        socket.set_reuse_address(true)?;
        let _ = socket.set_recv_buffer_size(2 << 20);
        socket.bind(&SocketAddrV4::new(Ipv4Addr::UNSPECIFIED, url.port).into())?;
        socket.join_multicast_v4(&url.group, &Ipv4Addr::UNSPECIFIED)?;
        let socket: UdpSocket = socket.into();
        socket.set_read_timeout(Some(Duration::from_millis(200)))?;
        let (tx, messages) = bounded(QUEUE_MESSAGES);
        let counters = Arc::new(ReceiveCounters::default());
        let stop = Arc::new(AtomicBool::new(false));
        let wanted: Vec<String> = channels.iter().map(|c| c.to_string()).collect();
        let (c, s) = (counters.clone(), stop.clone());
        std::thread::Builder::new()
            .name("lcm-udpm-in".into())
            .spawn(move || {
                let mut buf = vec![0u8; 65536];
                while !s.load(Ordering::Relaxed) {
                    let Ok((n, from)) = socket.recv_from(&mut buf) else {
                        continue;
                    };
                    if own_port == Some(from.port()) {
                        continue;
                    }
                    let Some((channel, payload)) = short_message(&buf[..n]) else {
                        if buf[..n].starts_with(b"LC03") {
                            c.fragmented.fetch_add(1, Ordering::Relaxed);
                        }
                        continue;
                    };
                    if !wanted.iter().any(|w| w == channel) {
                        continue;
                    }
                    let m = Received {
                        channel: channel.to_string(),
                        payload: payload.to_vec(),
                    };
                    let counter = if tx.try_send(m).is_ok() {
                        &c.messages
                    } else {
                        &c.dropped
                    };
                    counter.fetch_add(1, Ordering::Relaxed);
                }
            })?;
        Ok(Self {
            messages,
            counters,
            stop,
        })
    }

    /// The next message received, if one is waiting.
    pub fn try_recv(&self) -> Option<Received> {
        self.messages.try_recv().ok()
    }

    /// The figures so far.
    pub fn counters(&self) -> &ReceiveCounters {
        &self.counters
    }
}

impl Drop for UdpmReceiver {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
    }
}
