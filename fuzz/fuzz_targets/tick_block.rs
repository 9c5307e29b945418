//! The `/session/ticks` block codec over arbitrary bytes: `decode` (a block as a recording
//! holds it), `decode_raw_tick` and `encode_raw` (what the writer thread is handed), then the
//! block `encode_raw` made must decode. Errors, never a panic or an unbounded allocation.
#![no_main]
use libfuzzer_sys::fuzz_target;
use tandem_session::tick_block;

fuzz_target!(|data: &[u8]| {
    let mut ticks = Vec::new();
    let _ = tick_block::decode(data, &mut ticks);
    let _ = tick_block::decode_raw_tick(data);
    let mut block = Vec::new();
    if let Ok(summary) = tick_block::encode_raw(data, &mut block) {
        // A block made from raw rows always has their layout; its rows may still not be
        // valid ticks (the raw words are arbitrary), so only the length is checked.
        match tick_block::decode(&block, &mut ticks) {
            Ok(()) => assert_eq!(ticks.len(), summary.ticks),
            Err(e) => assert!(matches!(e, tick_block::BlockError::Row { .. } | tick_block::BlockError::Blob { .. }), "{e}"),
        }
    }
});
