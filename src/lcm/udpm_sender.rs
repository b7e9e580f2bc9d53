//! Publishing to an LCM `udpm://` URL from a thread of its own, so that the caller (the
//! tick loop) never waits on the network: it queues whole messages and the thread cuts
//! them into datagrams ([`super::udpm::datagrams`]) and sends them. A full queue drops
//! the message and counts it.
//!
//! Like LCM, the socket gets the URL's multicast TTL (0: the datagrams never leave the
//! host) and loops them back to local subscribers.

use std::net::{Ipv4Addr, UdpSocket};
use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};
use std::thread::JoinHandle;

use crossbeam_channel::Sender;

use super::udpm::{UdpmUrl, datagrams};

/// Messages waiting for the sender thread: a slow network loses messages beyond these,
/// never a tick (a tick queues a handful; a map is the largest, a few hundred kB).
const QUEUE_MESSAGES: usize = 64;

/// What a publisher did, so far.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct PublishStats {
    /// Messages handed to the socket whole.
    pub messages: u64,
    /// Datagrams sent.
    pub datagrams: u64,
    /// Messages dropped because the queue was full.
    pub dropped: u64,
    /// Messages (or fragments of them) the socket refused, and messages that could not
    /// be packed.
    pub send_errors: u64,
}

#[derive(Debug, Default)]
struct Counters {
    messages: AtomicU64,
    datagrams: AtomicU64,
    dropped: AtomicU64,
    send_errors: AtomicU64,
}

impl Counters {
    fn snapshot(&self) -> PublishStats {
        let get = |c: &AtomicU64| c.load(Ordering::Relaxed);
        PublishStats {
            messages: get(&self.messages),
            datagrams: get(&self.datagrams),
            dropped: get(&self.dropped),
            send_errors: get(&self.send_errors),
        }
    }
}

/// Publishes messages to one `udpm://` URL from its own thread: [`Self::publish`] only
/// queues (and drops when the queue is full), so the caller never waits on the network.
#[derive(Debug)]
pub struct UdpmPublisher {
    /// The sending socket's port (its datagrams' source port).
    local_port: Option<u16>,
    queue: Option<Sender<(&'static str, Vec<u8>)>>,
    thread: Option<JoinHandle<()>>,
    counters: Arc<Counters>,
}

impl UdpmPublisher {
    /// A publisher to `url`: checks, as LCM does, that the group can be reached (a host
    /// without a network has no route to it; `ip route add 224.0.0.0/4 dev lo` gives
    /// it one), then opens the socket with the URL's TTL and loopback on.
    pub fn open(url: &UdpmUrl) -> std::io::Result<Self> {
        let probe = UdpSocket::bind((Ipv4Addr::UNSPECIFIED, 0))?;
        probe.connect(url.addr()).map_err(|e| {
            std::io::Error::new(
                e.kind(),
                format!(
                    "no route to the multicast group {} ({e}); on a host without a \
                     network, `ip route add 224.0.0.0/4 dev lo` gives it one",
                    url.group
                ),
            )
        })?;
        let socket = UdpSocket::bind((Ipv4Addr::UNSPECIFIED, 0))?;
        socket.set_multicast_ttl_v4(u32::from(url.ttl))?;
        socket.set_multicast_loop_v4(true)?;
        Self::start(socket, url.addr().into())
    }

    /// A publisher sending from `socket` to `to` (tests send to a unicast socket).
    fn start(socket: UdpSocket, to: std::net::SocketAddr) -> std::io::Result<Self> {
        let local_port = socket.local_addr().ok().map(|a| a.port());
        let (tx, rx) = crossbeam_channel::bounded::<(&'static str, Vec<u8>)>(QUEUE_MESSAGES);
        let counters = Arc::new(Counters::default());
        let c = counters.clone();
        let thread = std::thread::Builder::new()
            .name("lcm-udpm".into())
            .spawn(move || {
                let mut seqno = 0u32;
                for (channel, payload) in rx {
                    let sent = datagrams(seqno, channel, &payload).is_ok_and(|ds| {
                        // Like LCM, the rest of a message is not sent after a refused
                        // fragment: the receiver could not complete it.
                        ds.iter().all(|d| {
                            let ok = socket.send_to(d, to).is_ok_and(|n| n == d.len());
                            if ok {
                                c.datagrams.fetch_add(1, Ordering::Relaxed);
                            }
                            ok
                        })
                    });
                    let counter = if sent { &c.messages } else { &c.send_errors };
                    counter.fetch_add(1, Ordering::Relaxed);
                    seqno = seqno.wrapping_add(1);
                }
            })?;
        Ok(Self {
            local_port,
            queue: Some(tx),
            thread: Some(thread),
            counters,
        })
    }

    /// Queues one message; false (and counted as dropped) when the queue is full or
    /// the publisher closed.
    pub fn publish(&self, channel: &'static str, payload: Vec<u8>) -> bool {
        let queued = self
            .queue
            .as_ref()
            .is_some_and(|q| q.try_send((channel, payload)).is_ok());
        if !queued {
            self.counters.dropped.fetch_add(1, Ordering::Relaxed);
        }
        queued
    }

    /// The port the datagrams are sent from (a receiver in this process skips them).
    pub fn local_port(&self) -> Option<u16> {
        self.local_port
    }

    /// The figures so far.
    pub fn stats(&self) -> PublishStats {
        self.counters.snapshot()
    }

    /// Sends what is queued, stops the thread and returns the final figures.
    pub fn close(&mut self) -> PublishStats {
        self.queue = None;
        if let Some(t) = self.thread.take() {
            // The thread only ends when the queue is closed; a panic in it would
            // only lose messages, which the counts show.
            let _ = t.join();
        }
        self.stats()
    }
}

impl Drop for UdpmPublisher {
    fn drop(&mut self) {
        self.close();
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::lcm::udpm::reassemble;

    #[test]
    fn published_messages_arrive_whole_and_in_order() {
        // A unicast socket on loopback stands for a subscriber: the same datagrams,
        // without depending on the host's multicast routes.
        let rx = UdpSocket::bind((Ipv4Addr::LOCALHOST, 0)).unwrap();
        rx.set_read_timeout(Some(std::time::Duration::from_secs(10)))
            .unwrap();
        let to = rx.local_addr().unwrap();
        let reader = std::thread::spawn(move || {
            let mut got = Vec::new();
            let mut buf = vec![0u8; 65_536];
            // 1 + 2 + 1 datagrams.
            for _ in 0..4 {
                let n = rx.recv(&mut buf).expect("a datagram within 10 s");
                got.push(buf[..n].to_vec());
            }
            got
        });
        let mut p =
            UdpmPublisher::start(UdpSocket::bind((Ipv4Addr::LOCALHOST, 0)).unwrap(), to).unwrap();
        let big: Vec<u8> = (0..100_000u32).map(|i| (i % 253) as u8).collect();
        assert!(p.publish("SLAM_POSE", vec![1, 2, 3]));
        assert!(p.publish("SLAM_MAP", big.clone()));
        assert!(p.publish("SLAM_POSE", vec![4]));
        let stats = p.close();
        let got = reassemble::messages(&reader.join().unwrap());
        assert_eq!(
            got,
            vec![
                (0, "SLAM_POSE".into(), vec![1, 2, 3]),
                (1, "SLAM_MAP".into(), big),
                (2, "SLAM_POSE".into(), vec![4]),
            ]
        );
        assert_eq!(
            stats,
            PublishStats {
                messages: 3,
                datagrams: 4,
                dropped: 0,
                send_errors: 0
            }
        );
        // After close nothing more is queued, and that is counted.
        assert!(!p.publish("SLAM_POSE", vec![]));
        assert_eq!(p.stats().dropped, 1);
    }

    #[test]
    fn unsendable_messages_are_counted_not_fatal() {
        let rx = UdpSocket::bind((Ipv4Addr::LOCALHOST, 0)).unwrap();
        let to = rx.local_addr().unwrap();
        let mut p =
            UdpmPublisher::start(UdpSocket::bind((Ipv4Addr::LOCALHOST, 0)).unwrap(), to).unwrap();
        assert!(p.publish("A\0B", vec![1]));
        assert!(p.publish("OK", vec![1]));
        let s = p.close();
        assert_eq!((s.messages, s.send_errors, s.datagrams), (1, 1, 1));
    }
}
