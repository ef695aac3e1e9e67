//! The scenario parser and validator never panic: on arbitrary text, on mutations of a real
//! scenario file, and on a real file with its numbers replaced by arbitrary floats (NaN,
//! infinities, negatives, huge values). Every outcome is a scenario or a one-line error that
//! names the file.

use std::path::Path;

use proptest::prelude::*;
use scorbot_sim::scenario::Scenario;

const FILE: &str = "fuzz.toml";

fn fig08() -> String {
    std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios/fig08_path.toml"))
        .unwrap()
}

/// Loads `text`; an error must be one line naming the file.
fn load(text: &str) {
    if let Err(error) = Scenario::from_toml(Path::new(FILE), text) {
        let message = error.to_string();
        assert!(message.starts_with(FILE), "{message}");
        assert!(!message.contains('\n'), "one line: {message}");
    }
}

/// Every number literal of `text` (as byte ranges).
fn number_spans(text: &str) -> Vec<std::ops::Range<usize>> {
    let bytes = text.as_bytes();
    let mut spans = Vec::new();
    let mut i = 0;
    while i < bytes.len() {
        let starts_number = (bytes[i].is_ascii_digit() || bytes[i] == b'-')
            && (i == 0 || matches!(bytes[i - 1], b' ' | b'[' | b','));
        if starts_number {
            let start = i;
            while i < bytes.len() && (bytes[i].is_ascii_digit() || b"-.eE+".contains(&bytes[i])) {
                i += 1;
            }
            spans.push(start..i);
        } else {
            i += 1;
        }
    }
    spans
}

fn any_float() -> impl Strategy<Value = f64> {
    prop_oneof![
        Just(f64::NAN),
        Just(f64::INFINITY),
        Just(f64::NEG_INFINITY),
        Just(0.0),
        Just(-0.0),
        Just(f64::MAX),
        Just(f64::MIN_POSITIVE),
        -1e3..1e3f64,
        any::<f64>(),
    ]
}

/// A float as TOML writes it.
fn toml_float(value: f64) -> String {
    if value.is_nan() {
        "nan".to_owned()
    } else if value.is_infinite() {
        if value > 0.0 { "inf" } else { "-inf" }.to_owned()
    } else {
        format!("{value:?}")
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(256))]

    #[test]
    fn arbitrary_text_never_panics(text in "\\PC{0,400}") {
        load(&text);
    }

    #[test]
    fn mutations_of_a_real_file_never_panic(
        edits in prop::collection::vec((any::<prop::sample::Index>(), 0usize..3, "\\PC{0,4}"), 1..6)
    ) {
        let mut text = fig08();
        for (position, kind, insert) in edits {
            let mut at = position.index(text.len() + 1);
            while !text.is_char_boundary(at) {
                at -= 1;
            }
            match kind {
                0 => text.insert_str(at, &insert),
                1 => {
                    let end = (at + insert.len().max(1)).min(text.len());
                    let end = (end..=text.len()).find(|&e| text.is_char_boundary(e)).unwrap_or(text.len());
                    text.replace_range(at..end, "");
                }
                _ => {
                    let end = (at + 1..=text.len()).find(|&e| text.is_char_boundary(e)).unwrap_or(text.len());
                    text.replace_range(at..end, &insert);
                }
            }
        }
        load(&text);
    }

    #[test]
    fn arbitrary_numbers_in_a_real_file_never_panic(
        picks in prop::collection::vec((any::<prop::sample::Index>(), any_float()), 1..8)
    ) {
        let original = fig08();
        let spans = number_spans(&original);
        prop_assume!(!spans.is_empty());
        let mut replacements: Vec<(std::ops::Range<usize>, String)> = picks
            .into_iter()
            .map(|(index, value)| (spans[index.index(spans.len())].clone(), toml_float(value)))
            .collect();
        replacements.sort_by_key(|(span, _)| std::cmp::Reverse(span.start));
        replacements.dedup_by_key(|(span, _)| span.start);
        let mut text = original;
        for (span, value) in replacements {
            text.replace_range(span, &value);
        }
        load(&text);
    }
}
