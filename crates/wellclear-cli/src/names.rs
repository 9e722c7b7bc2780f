//! Command-line values read by the names the library gives them: every enum
//! argument is parsed by its type's `FromStr`, so the command line, the files
//! and the reports spell each value the same way.

use std::ffi::OsStr;
use std::marker::PhantomData;
use std::str::FromStr;

use clap::builder::{PossibleValue, StyledStr, TypedValueParser};
use clap::error::{ContextKind, ContextValue, ErrorKind};
use wellclear_core::Named;
use wellclear_core::guidance::GuidanceLaw;

/// A clap value parser by `T::from_str`. `shown` are the values `--help`
/// lists; a bad value is a usage error (exit code 2) that lists them and,
/// with `explain`, gives the library's reason (a value can be malformed in
/// more ways than by its name).
#[derive(Clone, Debug)]
pub struct ByName<T> {
    shown: Vec<&'static str>,
    explain: bool,
    value: PhantomData<fn() -> T>,
}

/// The parser of a [`Named`] enum: its names.
pub fn named<T: Named>() -> ByName<T> {
    ByName {
        shown: T::ALL.iter().map(|v| v.name()).collect(),
        explain: false,
        value: PhantomData,
    }
}

/// The parser of a guidance law: `spn`, `sor` or `optimal(m=M, n=N)`.
pub fn guidance_law() -> ByName<GuidanceLaw> {
    ByName {
        shown: vec!["spn", "sor", "optimal(m=M, n=N)"],
        explain: true,
        value: PhantomData,
    }
}

/// The parser of a set of sensors: `paper`, `adsb`, `adsb+camera`, …
pub fn sensor_set() -> ByName<wellclear_sense::kind::SensorSet> {
    use wellclear_sense::SensorKind;
    ByName {
        shown: SensorKind::ALL
            .iter()
            .map(|k| k.name())
            .chain(["KIND+KIND"])
            .collect(),
        explain: true,
        value: PhantomData,
    }
}

impl<T> TypedValueParser for ByName<T>
where
    T: FromStr<Err: std::fmt::Display> + Clone + Send + Sync + 'static,
{
    type Value = T;

    fn parse_ref(
        &self,
        cmd: &clap::Command,
        arg: Option<&clap::Arg>,
        value: &OsStr,
    ) -> Result<T, clap::Error> {
        let text = value.to_string_lossy();
        text.parse::<T>().map_err(|reason| {
            let mut error = clap::Error::new(ErrorKind::InvalidValue).with_cmd(cmd);
            if let Some(arg) = arg {
                error.insert(
                    ContextKind::InvalidArg,
                    ContextValue::String(arg.to_string()),
                );
            }
            error.insert(
                ContextKind::InvalidValue,
                ContextValue::String(text.into_owned()),
            );
            error.insert(
                ContextKind::ValidValue,
                ContextValue::Strings(self.shown.iter().map(|s| (*s).to_owned()).collect()),
            );
            if self.explain {
                error.insert(
                    ContextKind::Suggested,
                    ContextValue::StyledStrs(vec![StyledStr::from(reason.to_string())]),
                );
            }
            error
        })
    }

    fn possible_values(&self) -> Option<Box<dyn Iterator<Item = PossibleValue> + '_>> {
        Some(Box::new(self.shown.iter().map(|s| PossibleValue::new(*s))))
    }
}

/// The three values of an `N,E,D` option (`flag` names it in the error),
/// `None` when it was not given: clap splits the list, this checks its
/// length.
pub fn ned_triple(flag: &str, values: &[f64]) -> Result<Option<[f64; 3]>, crate::BadInput> {
    match values {
        [] => Ok(None),
        [n, e, d] => Ok(Some([*n, *e, *d])),
        _ => Err(crate::BadInput(format!(
            "{flag}: expected N,E,D (3 values), got {}",
            values.len()
        ))),
    }
}
