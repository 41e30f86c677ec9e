//! A preset file's text: read as a system or refused with a message, and a small accepted
//! system run for a few hundred events, without a panic.
#![no_main]

use clump::run::preset::Preset;
use clump::sim::AnySimulation;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let Ok(preset) = Preset::parse(text, "fuzz.toml") else {
        return;
    };
    let Ok(config) = preset.config() else {
        return;
    };
    // Larger systems take longer to set up than a fuzzing step should; their validation has
    // run above.
    if config.n > 2000 {
        return;
    }
    if let Ok(mut sim) = AnySimulation::new(&config) {
        let _ = sim.advance_until(preset.t_end.unwrap_or(1.0), 300);
        let _ = sim.measure();
    }
});
