//! The readers of user files on damaged and arbitrary input: a preset file is read or refused
//! with one sentence, a checkpoint is read whole or refused, and neither ever panics. Inputs
//! are drawn by proptest with a fixed seed, so that a run is reproducible.
use std::path::Path;

use clump::io::checkpoint;
use clump::run::preset::{self, Preset};
use proptest::prelude::*;
use proptest::test_runner::{Config, RngSeed};

fn config(cases: u32) -> Config {
    Config {
        cases,
        rng_seed: RngSeed::Fixed(0x9a75_e125),
        failure_persistence: None,
        ..Config::default()
    }
}

/// The built-in preset files, as a user would copy and edit them.
fn builtin_texts() -> Vec<String> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/presets");
    let mut paths: Vec<_> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x == "toml"))
        .collect();
    paths.sort();
    paths
        .iter()
        .map(|p| std::fs::read_to_string(p).unwrap())
        .collect()
}

/// The largest char boundary of `s` at or below `i`.
fn boundary(s: &str, i: usize) -> usize {
    (0..=i.min(s.len()))
        .rev()
        .find(|&k| s.is_char_boundary(k))
        .unwrap_or(0)
}

/// Parses a preset: it must be read, with a system that validates, or refused with one
/// sentence on one line that names the file.
fn read_or_refuse(text: &str) -> Result<(), TestCaseError> {
    match Preset::parse(text, "edited.toml") {
        Ok(preset) => {
            prop_assert!(preset.config().is_ok(), "a preset read is a valid system");
        }
        Err(e) => {
            let message = e.to_string();
            prop_assert!(!message.contains('\n'), "more than one line: {message}");
            prop_assert!(
                message.contains("edited.toml"),
                "the file is not named: {message}"
            );
        }
    }
    Ok(())
}

/// A value of any TOML type, sensible or not.
fn any_value() -> impl Strategy<Value = String> {
    prop_oneof![
        any::<i64>().prop_map(|v| v.to_string()),
        any::<f64>().prop_map(|v| format!("{v:?}")),
        Just("nan".to_string()),
        Just("-inf".to_string()),
        Just("1e400".to_string()),
        Just("0".to_string()),
        Just("-1".to_string()),
        any::<bool>().prop_map(|v| v.to_string()),
        "[a-z0-9 .é-]{0,12}".prop_map(|s| format!("\"{s}\"")),
        Just("[1, 2]".to_string()),
        Just("{ a = 1 }".to_string()),
    ]
}

/// Every key a preset may have, and one it may not.
fn keys() -> Vec<&'static str> {
    let mut keys = preset::KEYS.to_vec();
    keys.push("unknown-key");
    keys
}

proptest! {
    #![proptest_config(config(384))]

    /// A stretch of a built-in preset replaced by arbitrary text (a deleted line, a typo, a
    /// pasted fragment, a cut in the middle of a multi-byte character's neighbours).
    #[test]
    fn an_edited_preset_is_read_or_refused_in_one_sentence(
        which in any::<prop::sample::Index>(),
        at in any::<prop::sample::Index>(),
        cut in 0usize..48,
        insert in "\\PC{0,16}",
    ) {
        let texts = builtin_texts();
        let text = &texts[which.index(texts.len())];
        let start = boundary(text, at.index(text.len() + 1));
        let end = boundary(text, start + cut).max(start);
        let edited = format!("{}{insert}{}", &text[..start], &text[end..]);
        read_or_refuse(&edited)?;
    }

    /// Every key set to a value of any type, added to or replacing its line in a preset.
    #[test]
    fn any_value_for_any_key_is_read_or_refused_in_one_sentence(
        which in any::<prop::sample::Index>(),
        key in prop::sample::select(keys()),
        value in any_value(),
    ) {
        let texts = builtin_texts();
        let text = &texts[which.index(texts.len())];
        let line = format!("{key} = {value}");
        let mut replaced = false;
        let mut lines: Vec<String> = text
            .lines()
            .map(|l| {
                if l.split('=').next().is_some_and(|k| k.trim() == key) {
                    replaced = true;
                    line.clone()
                } else {
                    l.to_string()
                }
            })
            .collect();
        if !replaced {
            lines.push(line);
        }
        read_or_refuse(&lines.join("\n"))?;
    }
}

proptest! {
    #![proptest_config(config(256))]

    /// A checkpoint with bytes flipped, cut short or lengthened is refused (its CRC-32 covers
    /// the payload, its header is checked field by field); none is misread.
    #[test]
    fn a_damaged_checkpoint_is_refused(
        flips in prop::collection::vec((any::<prop::sample::Index>(), 1u8..=255), 0..4),
        keep in any::<prop::sample::Index>(),
        tail in prop::collection::vec(any::<u8>(), 0..8),
    ) {
        let dir = std::env::temp_dir().join(format!("clump-parsers-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("c.bin");
        let value = (vec![1.5f64, -2.0, 3.25], "state".to_string(), 42u64);
        checkpoint::write(&path, &value).unwrap();
        let whole = std::fs::read(&path).unwrap();
        let mut bytes = whole.clone();
        for (at, x) in &flips {
            let i = at.index(bytes.len());
            bytes[i] ^= x;
        }
        bytes.truncate(keep.index(bytes.len() + 1));
        bytes.extend_from_slice(&tail);
        let read: Result<(Vec<f64>, String, u64), _> = checkpoint::decode(&bytes, "c.bin");
        if bytes == whole {
            prop_assert_eq!(read.unwrap(), value);
        } else {
            prop_assert!(read.is_err(), "a damaged checkpoint was read");
        }
    }
}
