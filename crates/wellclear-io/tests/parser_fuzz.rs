//! The scenario parser never panics: arbitrary text and mutated valid files
//! give either a scenario or a one-line error naming the file.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use proptest::prelude::*;
use wellclear_io::{BUILTINS, parse_scenario};

fn check(text: &str) -> Result<(), TestCaseError> {
    match parse_scenario(text, "fuzz.toml") {
        Ok((scenario, _)) => prop_assert!(scenario.validate().is_ok()),
        Err(e) => {
            let message = e.to_string();
            prop_assert!(message.starts_with("fuzz.toml"), "{message}");
            prop_assert!(!message.contains('\n'), "{message}");
        }
    }
    Ok(())
}

/// `text` with its `nth` number (a run of digits and dots) replaced by `value`.
fn replace_nth_number(text: &str, nth: usize, value: &str) -> String {
    let mut count = 0;
    let mut out = String::new();
    let mut rest = text;
    while let Some(pos) = rest.find(|c: char| c.is_ascii_digit()) {
        let end = rest[pos..]
            .find(|c: char| !(c.is_ascii_digit() || c == '.'))
            .map_or(rest.len(), |e| pos + e);
        out.push_str(&rest[..pos]);
        out.push_str(if count == nth { value } else { &rest[pos..end] });
        count += 1;
        rest = &rest[end..];
    }
    out.push_str(rest);
    out
}

/// One edit of a valid file: delete, insert or replace a run of characters.
fn mutation() -> impl Strategy<Value = (usize, usize, usize, String)> {
    (
        0..BUILTINS.len(),
        any::<usize>(),
        0usize..8,
        prop_oneof![
            Just(String::new()),
            "[a-z_]{1,8}",
            "-?[0-9]{1,4}(\\.[0-9]{1,3})?",
            Just("nan".to_owned()),
            Just("inf".to_owned()),
            Just("-0.0".to_owned()),
            "[\\[\\]=\",.\\n#]{1,3}",
            any::<char>().prop_map(String::from),
        ],
    )
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(3000))]

    #[test]
    fn arbitrary_text_does_not_panic(text in ".{0,300}") {
        check(&text)?;
    }

    #[test]
    fn mutated_valid_files_do_not_panic(edits in prop::collection::vec(mutation(), 1..4)) {
        let mut text = BUILTINS[edits[0].0].1.to_owned();
        for (_, at, delete, insert) in &edits {
            let chars: Vec<char> = text.chars().collect();
            let start = at % (chars.len() + 1);
            let end = (start + delete).min(chars.len());
            text = chars[..start].iter().collect::<String>() + insert + &chars[end..].iter().collect::<String>();
        }
        check(&text)?;
    }

    #[test]
    fn mutated_numbers_do_not_panic(
        index in 0..BUILTINS.len(),
        value in prop_oneof![
            any::<f64>().prop_map(|v| format!("{v:?}")),
            Just("nan".to_owned()), Just("-inf".to_owned()), Just("1e308".to_owned()),
            Just("0".to_owned()), Just("-1".to_owned()), Just("\"x\"".to_owned()),
        ],
        nth in 0usize..40,
    ) {
        // Replace the nth number of a valid file.
        let out = replace_nth_number(BUILTINS[index].1, nth, &value);
        check(&out)?;
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    /// Whatever the parser accepts also simulates without a panic or a
    /// non-finite result.
    #[test]
    fn accepted_mutations_simulate(
        index in 0..BUILTINS.len(),
        value in prop_oneof![
            (-1e6f64..1e6).prop_map(|v| format!("{v:?}")),
            Just("1e7".to_owned()), Just("0.001".to_owned()), Just("-1e7".to_owned()),
        ],
        nth in 0usize..40,
    ) {
        let out = replace_nth_number(BUILTINS[index].1, nth, &value);
        if let Ok((mut scenario, _)) = parse_scenario(&out, "fuzz.toml") {
            // Bound the run time of the test, not the behaviour.
            scenario.simulation.max_time_s = Some(scenario.max_time_s().min(30.0));
            scenario.simulation.rate_hz = scenario.simulation.rate_hz.min(200.0);
            let rate_hz = scenario.simulation.rate_hz;
            for sensor in &mut scenario.sensing.sensors {
                if let wellclear_sense::SensorConfig::Paper(paper) = sensor {
                    paper.rate_hz = paper.rate_hz.min(rate_hz);
                }
            }
            let summary = wellclear_sim::run(&scenario, &mut wellclear_sim::NullObserver);
            prop_assert!(summary.is_ok(), "{summary:?}");
            if let Ok(summary) = summary {
                prop_assert!(summary.cost.is_finite(), "{summary:?}");
            }
        }
    }
}
