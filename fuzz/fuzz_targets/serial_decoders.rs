//! The serial decoders of the hardware plugin: the MBot board's framing and messages
//! (first byte even) or the RPLidar stream and turn assembly (odd), fed in pieces whose
//! sizes come from the input. Nothing may panic; every delivered board frame must decode
//! or be refused with an error.
#![no_main]

use botlab::hardware::lidar_turns::TurnAssembler;
use botlab::hardware::mbot_frame::FrameDecoder;
use botlab::hardware::mbot_messages::BoardMessage;
use botlab::hardware::rplidar_stream::{LidarDecoder, LidarEvent};

libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    let Some((&pick, rest)) = data.split_first() else {
        return;
    };
    // Piece sizes 1..=16 from the selector's high bits, so splits vary with the input.
    let piece = 1 + (pick >> 4) as usize;
    if pick % 2 == 0 {
        let mut d = FrameDecoder::new();
        let mut frames = Vec::new();
        for chunk in rest.chunks(piece) {
            d.push(chunk, &mut frames);
        }
        for f in &frames {
            let _ = BoardMessage::decode(f.topic, &f.payload);
        }
    } else {
        let mut d = LidarDecoder::new();
        let mut turns = TurnAssembler::new(0.0, 100, 1.0);
        let mut events = Vec::new();
        for (k, chunk) in rest.chunks(piece).enumerate() {
            d.push(chunk, &mut events);
            for e in events.drain(..) {
                if let LidarEvent::Sample(s) = e {
                    let _ = turns.push(s, k as f64 * 1e-3);
                }
            }
        }
    }
});
