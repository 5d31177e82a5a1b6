//! A log cut short (a run killed midway, a partial copy) reads every
//! complete chunk before the cut; a corrupt whole log is an error.

mod common;

use common::run;
use twin_record::{Frame, LogOptions, LogReader, ReadError};

/// `(offset, length, steps in it)` of every chunk that holds steps.
fn chunks(bytes: &[u8]) -> Vec<(usize, usize, u64)> {
    let summary = mcap::Summary::read(bytes).unwrap().unwrap();
    let dt_ns = 1e9 / 30.0;
    let commands = summary
        .channels
        .values()
        .find(|c| c.topic == "/twin/commands")
        .unwrap()
        .id;
    summary
        .chunk_indexes
        .iter()
        .filter(|c| c.message_index_offsets.contains_key(&commands))
        .map(|c| {
            // Steps k with t_k in [start, end] (the first chunk also has the
            // start messages at t = 0).
            let first = (c.message_start_time as f64 / dt_ns).round() as u64;
            let last = (c.message_end_time as f64 / dt_ns).round() as u64;
            (
                c.chunk_start_offset as usize,
                c.chunk_length as usize,
                last - first + 1,
            )
        })
        .collect()
}

#[test]
fn a_log_cut_mid_chunk_reads_every_complete_chunk_before_it() {
    let run = run(LogOptions::default());
    let chunks = chunks(&run.bytes);
    assert!(
        chunks.len() >= 4,
        "the test log has several chunks: {chunks:?}"
    );
    for cut_chunk in [1, 2, chunks.len() - 1] {
        let (offset, length, steps) = chunks[cut_chunk];
        let before: u64 = chunks[..cut_chunk].iter().map(|c| c.2).sum();
        // Cut inside the chunk: its steps are lost; cut right after it
        // (before its message indexes): they are read.
        for (cut, complete_steps) in [
            (offset + 1, before),
            (offset + length / 3, before),
            (offset + 2 * length / 3, before),
            (offset + length, before + steps),
        ] {
            let log = LogReader::from_bytes(run.bytes[..cut].to_vec()).unwrap();
            assert!(!log.is_complete());
            assert_eq!(log.info(), &run.info);
            let mut frames = log.frames();
            let read: Vec<Frame<'static>> = frames.by_ref().map(|f| f.unwrap()).collect();
            assert_eq!(
                read.len() as u64,
                complete_steps,
                "cut at {cut} in chunk {cut_chunk}"
            );
            for (f, r) in read.iter().zip(&run.records) {
                assert_eq!(f, &Frame::from_record(r, &run.info));
            }
            assert!(frames.run_end().is_none());
            // A cut inside a record is reported; a cut between records
            // just ends the file.
            assert_eq!(frames.stopped_early().is_some(), cut < offset + length);
        }
    }
}

#[test]
fn a_log_cut_after_its_data_reads_whole_but_without_a_footer() {
    let run = run(LogOptions::default());
    let summary = mcap::Summary::read(&run.bytes).unwrap().unwrap();
    let last = summary.chunk_indexes.last().unwrap();
    let end = (last.chunk_start_offset + last.chunk_length) as usize;
    let log = LogReader::from_bytes(run.bytes[..end + 1].to_vec()).unwrap();
    assert!(!log.is_complete());
    let mut frames = log.frames();
    assert_eq!(frames.by_ref().count(), run.records.len());
    assert!(frames.run_end().is_some());
}

#[test]
fn a_log_cut_before_its_first_step_has_no_frames() {
    let run = run(LogOptions::default());
    let (offset, _, _) = chunks(&run.bytes)[0];
    let log = LogReader::from_bytes(run.bytes[..offset + 10].to_vec()).unwrap();
    assert_eq!(log.frames().count(), 0);
    assert_eq!(log.info().robots.len(), 4);
}

#[test]
fn a_corrupt_chunk_in_a_whole_log_is_an_error() {
    let run = run(LogOptions::default());
    let (offset, length, _) = chunks(&run.bytes)[2];
    let _ = length;
    let mut bytes = run.bytes.clone();
    // The chunk's CRC of its records (opcode 1, length 8, start and end
    // times 8 + 8, uncompressed size 8, then the CRC): the records no
    // longer match it. (Flipping a byte of the records themselves may hit
    // a message's field lengths first, which reads as a bad message.)
    bytes[offset + 33] ^= 0xff;
    let log = LogReader::from_bytes(bytes).unwrap();
    let err = log.frames().find_map(Result::err).expect("an error");
    assert!(matches!(err, ReadError::Corrupt(_)), "{err}");
    assert!(err.to_string().contains("corrupt log"), "{err}");
}
