//! Issue 6: property tests of the serial decoders, on seeded random streams: random
//! bytes never panic them, and valid packets embedded in random garbage are all
//! recovered, in order, whatever the pieces the stream arrives in.

use botlab::hardware::mbot_frame::{Frame, FrameDecoder};
use botlab::hardware::mbot_messages::{BoardMessage, MotorVel, Pose2D, Topic, Twist2D};
use botlab::hardware::rplidar::{Descriptor, Sample};
use botlab::hardware::rplidar_stream::{LidarDecoder, LidarEvent};
use rand::{RngExt, SeedableRng};
use rand_xoshiro::Xoshiro256PlusPlus;

fn garbage(rng: &mut Xoshiro256PlusPlus, max: usize) -> Vec<u8> {
    let n = rng.random_range(0..=max);
    (0..n).map(|_| rng.random::<u8>()).collect()
}

/// Feeds `stream` in random pieces of 1..=64 bytes.
fn feed_in_pieces<T>(
    rng: &mut Xoshiro256PlusPlus,
    stream: &[u8],
    mut push: impl FnMut(&[u8], &mut Vec<T>),
) -> Vec<T> {
    let mut out = Vec::new();
    let mut at = 0;
    while at < stream.len() {
        let n = rng.random_range(1..=64).min(stream.len() - at);
        push(&stream[at..at + n], &mut out);
        at += n;
    }
    out
}

#[test]
fn random_bytes_never_panic_the_decoders() {
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(6);
    let mut board = FrameDecoder::new();
    let mut lidar = LidarDecoder::new();
    let mut frames = Vec::new();
    let mut events = Vec::new();
    // Random bytes, and random bytes rich in sync bytes (0xFF, 0xFE, 0xA5, 0x5A).
    for round in 0..2_000 {
        let mut bytes = garbage(&mut rng, 300);
        if round % 2 == 1 {
            for b in bytes.iter_mut() {
                if rng.random_bool(0.3) {
                    *b = [0xFF, 0xFE, 0xA5, 0x5A][rng.random_range(0..4)];
                }
            }
        }
        board.push(&bytes, &mut frames);
        lidar.push(&bytes, &mut events);
        for f in frames.drain(..) {
            // Any frame that passes both checksums decodes to a message or an error.
            let _ = BoardMessage::decode(f.topic, &f.payload);
        }
        events.clear();
        // A descriptor now and then, so the lidar decoder visits every state.
        if round % 7 == 0 {
            lidar.push(&Descriptor::SCAN.encode(), &mut events);
        }
    }
    assert!(board.stats.skipped_bytes > 100_000, "{:?}", board.stats);
    assert!(lidar.stats.skipped_bytes > 0);
}

#[test]
fn board_packets_in_garbage_are_all_recovered() {
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(61);
    let mut sent = Vec::new();
    let mut stream = Vec::new();
    for i in 0..3_000 {
        stream.extend(garbage(&mut rng, 40));
        let u = i as i64;
        let f = |x: u64| (x as f32) * 0.01 - 1.0;
        let msg = match i % 4 {
            0 => BoardMessage::Timesync {
                utime: rng.random(),
            },
            1 => BoardMessage::Odometry(Pose2D {
                utime: u,
                x: f(rng.random_range(0..200)),
                y: -1.0,
                theta: 0.5,
            }),
            2 => BoardMessage::Vel(Twist2D {
                utime: u,
                vx: 0.2,
                vy: 0.0,
                wz: f(rng.random_range(0..200)),
            }),
            _ => BoardMessage::MotorVel(MotorVel {
                utime: u,
                velocity: [1.0, -1.0, f(rng.random_range(0..200))],
            }),
        };
        stream.extend(msg.encode_frame());
        sent.push(msg);
    }
    let mut d = FrameDecoder::new();
    let frames: Vec<Frame> = feed_in_pieces(&mut rng, &stream, |b, out| d.push(b, out));
    // Garbage may by chance form a frame that passes both checksums (about 1 in 2^24
    // per sync byte); such frames are extra, never instead of a real one.
    let got: Vec<BoardMessage> = frames
        .iter()
        .filter(|f| Topic::from_id(f.topic).is_some())
        .filter_map(|f| BoardMessage::decode(f.topic, &f.payload).ok())
        .collect();
    let mut it = got.iter();
    for (k, m) in sent.iter().enumerate() {
        assert!(it.any(|g| g == m), "packet {k} ({m:?}) lost");
    }
    let spurious = frames.len() - sent.len();
    eprintln!(
        "board: {} packets recovered, {spurious} spurious, {:?}",
        sent.len(),
        d.stats
    );
    assert!(
        d.stats.dropped() > 0,
        "garbage produced rejected candidates"
    );
}

#[test]
fn lidar_samples_after_garbage_are_all_recovered() {
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(62);
    // Garbage before the descriptor, then samples with garbage bytes that fail the
    // check bits (bit 0 of the first byte equal to bit 1) between them.
    let mut stream = garbage(&mut rng, 200);
    stream.extend(Descriptor::SCAN.encode());
    let mut sent = Vec::new();
    for i in 0..5_000u32 {
        if rng.random_bool(0.2) {
            let k = rng.random_range(1..4);
            stream.extend((0..k).map(|_| rng.random::<u8>() & !0b11));
        }
        let s = Sample {
            start: i % 360 == 0,
            quality: rng.random_range(0..64),
            angle_q6: ((i % 360) * 64) as u16,
            distance_q2: rng.random(),
        };
        stream.extend(s.encode());
        sent.push(s);
    }
    let mut d = LidarDecoder::new();
    let events: Vec<LidarEvent> = feed_in_pieces(&mut rng, &stream, |b, out| d.push(b, out));
    let got: Vec<Sample> = events
        .iter()
        .filter_map(|e| match e {
            LidarEvent::Sample(s) => Some(*s),
            _ => None,
        })
        .collect();
    assert_eq!(got, sent);
    assert!(d.stats.bad_samples > 500, "{:?}", d.stats);
}
