//! A checkpoint's payload behind a valid header and checksum: decoded and checked as
//! `clump run --resume` does, and an accepted state run for a few hundred events, without a
//! panic.
#![no_main]

use clump::io::checkpoint;
use clump::run::decode_checkpoint;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|payload: &[u8]| {
    let bytes = checkpoint::frame(payload);
    if let Ok((plan, mut sim)) = decode_checkpoint(&bytes, "fuzz.bin") {
        let _ = sim.advance_until(plan.t_end, 300);
        let _ = sim.measure();
        let _ = sim.snapshot();
    }
});
