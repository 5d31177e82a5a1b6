use proptest::prelude::*;

use super::*;
use crate::client;

fn framed(msg: &FromChild) -> Vec<u8> {
    let mut body = Vec::new();
    client::encode(msg, &mut body);
    let mut out = (body.len() as u32).to_le_bytes().to_vec();
    out.extend(body);
    out
}

#[test]
fn step_round_trip() {
    let msg = FromChild::Step(Step {
        iteration: 7,
        initializing: true,
        commands: vec![[0.1, -0.2], [f64::NAN, 3.0]],
    });
    let bytes = framed(&msg);
    // 4 length + 1 kind + 8 iteration + 1 flags + 4 n + 2 * 16.
    assert_eq!(bytes.len(), 4 + 1 + 8 + 1 + 4 + 32);
    let mut buf = Vec::new();
    let got = read_message(&mut bytes.as_slice(), &mut buf)
        .unwrap()
        .unwrap();
    let FromChild::Step(s) = got else {
        panic!("{got:?}")
    };
    assert_eq!((s.iteration, s.initializing), (7, true));
    assert_eq!(s.commands[0], [0.1, -0.2]);
    assert!(s.commands[1][0].is_nan());
}

#[test]
fn barrier_and_qp_round_trip() {
    let b = FromChild::Barrier(BarrierRequest {
        walls: true,
        speed_set: false,
        safety_distance_m: 0.17,
        gain: 100.0,
        boundary: [-1.6, 1.6, -1.0, 1.0],
        faces_mps: [0.2; 8],
        points: vec![[0.0, 0.0], [0.3, 0.1]],
        nominal: vec![[0.1, 0.0], [-0.1, 0.0]],
    });
    let q = FromChild::Qp(QpRequest {
        n: 2,
        h: Some(vec![2.0, 0.0, 0.0, 2.0]),
        f: vec![-1.0, 1.0],
        a: vec![1.0, 1.0],
        b: vec![0.5],
    });
    for msg in [b, q] {
        let bytes = framed(&msg);
        let mut buf = Vec::new();
        assert_eq!(
            read_message(&mut bytes.as_slice(), &mut buf)
                .unwrap()
                .unwrap(),
            msg
        );
    }
}

#[test]
fn json_messages_round_trip_and_reject_unknown_fields() {
    let init = FromChild::Init(Box::new(Init {
        number_of_robots: 2,
        poses: vec![[0.0, 0.0, 0.0], [0.5, 0.0, 1.0]],
        initial_conditions: vec![],
        initialize: false,
        use_distance_sensors: true,
        obstacles: vec![[[0.0, 0.5], [0.5, 0.5]]],
        show_figure: false,
        sim_in_real_time: false,
    }));
    let bytes = framed(&init);
    let mut buf = Vec::new();
    assert_eq!(
        read_message(&mut bytes.as_slice(), &mut buf)
            .unwrap()
            .unwrap(),
        init
    );
    let mut bad = vec![kind::INIT];
    bad.extend_from_slice(br#"{"number_of_robots": 1, "poses": [[0,0,0]], "colour": 3}"#);
    let e = decode(&bad).unwrap_err();
    assert!(e.to_string().contains("colour"), "{e}");
}

#[test]
fn malformed_messages_are_named_errors() {
    // Unknown kind.
    assert!(matches!(
        decode(&[0x42]),
        Err(ProtocolError::UnknownKind(0x42))
    ));
    // A STEP claiming 1000 robots with the bytes of one.
    let mut step = vec![kind::STEP];
    step.extend_from_slice(&1u64.to_le_bytes());
    step.push(0);
    step.extend_from_slice(&1000u32.to_le_bytes());
    step.extend_from_slice(&[0; 16]);
    let e = decode(&step).unwrap_err().to_string();
    assert!(e.contains("STEP") && e.contains("1000"), "{e}");
    // Trailing bytes.
    let mut step = vec![kind::STEP];
    step.extend_from_slice(&1u64.to_le_bytes());
    step.push(0);
    step.extend_from_slice(&0u32.to_le_bytes());
    step.push(9);
    assert!(decode(&step).unwrap_err().to_string().contains("too many"));
    // A length over the limit is refused before reading it.
    let huge = ((MAX_MESSAGE_BYTES + 1) as u32).to_le_bytes();
    let mut buf = Vec::new();
    assert!(matches!(
        read_message(&mut huge.as_slice(), &mut buf),
        Err(ProtocolError::TooLong(_))
    ));
    // Closed mid-message.
    let cut = [10u8, 0, 0, 0, kind::STEP, 1, 2];
    assert!(matches!(
        read_message(&mut cut.as_slice(), &mut buf),
        Err(ProtocolError::Truncated)
    ));
    // Closed between messages.
    assert!(
        read_message(&mut [].as_slice(), &mut buf)
            .unwrap()
            .is_none()
    );
}

/// A stream that hands out bytes a few at a time and times out in between.
struct Dribble {
    bytes: Vec<u8>,
    at: usize,
    chunk: usize,
    tick: bool,
}

impl std::io::Read for Dribble {
    fn read(&mut self, out: &mut [u8]) -> std::io::Result<usize> {
        self.tick = !self.tick;
        if self.tick {
            return Err(std::io::ErrorKind::WouldBlock.into());
        }
        let k = self.chunk.min(out.len()).min(self.bytes.len() - self.at);
        out[..k].copy_from_slice(&self.bytes[self.at..self.at + k]);
        self.at += k;
        Ok(k)
    }
}

#[test]
fn frame_reader_survives_timeouts_inside_messages() {
    let msgs = [
        FromChild::Verdict,
        FromChild::Step(Step {
            iteration: 1,
            initializing: false,
            commands: vec![[0.05, 0.0]; 3],
        }),
        FromChild::Verdict,
    ];
    let bytes: Vec<u8> = msgs.iter().flat_map(framed).collect();
    let mut d = Dribble {
        bytes,
        at: 0,
        chunk: 5,
        tick: false,
    };
    let mut r = FrameReader::default();
    let mut got = Vec::new();
    for _ in 0..1000 {
        match r.poll(&mut d).unwrap() {
            Polled::Message(m) => got.push(m),
            Polled::Pending => {}
            Polled::Closed => break,
        }
    }
    assert_eq!(got, msgs);
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 2000, ..ProptestConfig::default() })]
    /// Garbage never panics the decoder: it is a message or an error.
    #[test]
    fn garbage_never_panics(bytes in proptest::collection::vec(any::<u8>(), 0..300)) {
        let _ = decode(&bytes);
        let mut buf = Vec::new();
        let _ = read_message(&mut bytes.as_slice(), &mut buf);
        let mut r = FrameReader::default();
        let _ = r.poll(&mut bytes.as_slice());
    }

    /// Valid STEPs with a byte flipped are decoded or refused, never a panic.
    #[test]
    fn corrupted_steps_never_panic(n in 0usize..8, at in 0usize..200, bit in 0u8..8) {
        let msg = FromChild::Step(Step { iteration: 3, initializing: false, commands: vec![[0.1, 0.2]; n] });
        let mut body = Vec::new();
        client::encode(&msg, &mut body);
        let k = at % body.len();
        body[k] ^= 1 << bit;
        let _ = decode(&body);
    }
}
