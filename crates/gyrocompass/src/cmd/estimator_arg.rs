//! Estimator names on the command line, all from the pipeline's registry
//! ([`gyrocompass_pipeline::estimator::REGISTRY`]): the value parser of `process --estimator`
//! (its possible values and their help), and the `montecarlo --estimators` list (its help, its
//! default and its message for an unknown name).

use std::sync::LazyLock;

use clap::builder::{PossibleValue, PossibleValuesParser, TypedValueParser};
use gyrocompass_pipeline::estimator::{self, Estimator, REGISTRY};

use crate::exit::usage;

/// The value parser of one estimator name: the registry's names are the possible values (shown
/// with their help in `--help`, listed when a name is unknown).
pub fn parser() -> impl TypedValueParser<Value = Estimator> {
    PossibleValuesParser::new(
        REGISTRY
            .iter()
            .map(|e| PossibleValue::new(e.name).help(e.help)),
    )
    .try_map(|name: String| {
        Estimator::parse(&name).ok_or_else(|| format!("unknown estimator {name:?}"))
    })
}

/// Every registry name, comma-separated: the default of a list of estimators.
pub static ALL_NAMES: LazyLock<String> =
    LazyLock::new(|| estimator::names().collect::<Vec<_>>().join(","));

/// The help of a list of estimators.
pub fn list_help() -> String {
    format!(
        "Estimators, comma-separated: {}",
        estimator::names().collect::<Vec<_>>().join(", ")
    )
}

/// Parses a list of estimator names (`--estimators`, each name trimmed); an unknown name is bad
/// usage listing the registry's names.
pub fn parse_list(flag: &str, names: &[String]) -> anyhow::Result<Vec<Estimator>> {
    names
        .iter()
        .map(|n| {
            Estimator::parse(n.trim()).ok_or_else(|| {
                usage(format!(
                    "{flag}: unknown estimator {n:?} (known: {})",
                    estimator::names().collect::<Vec<_>>().join(", ")
                ))
            })
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use clap::Parser;

    use super::*;
    use crate::cli::{Cli, Command};

    fn process(name: &str) -> Result<Estimator, String> {
        let args = ["gyrocompass", "process", "log.csv", "--estimator", name];
        match Cli::try_parse_from(args) {
            Ok(Cli {
                command: Command::Process(p),
            }) => Ok(p.pipeline.estimator),
            Ok(other) => Err(format!("parsed as {other:?}")),
            Err(e) => Err(e.to_string()),
        }
    }

    fn montecarlo(list: &str) -> anyhow::Result<Vec<Estimator>> {
        let args = ["gyrocompass", "montecarlo", "--estimators", list];
        match Cli::try_parse_from(args) {
            Ok(Cli {
                command: Command::Montecarlo(m),
            }) => parse_list("--estimators", &m.estimators),
            Ok(other) => anyhow::bail!("parsed as {other:?}"),
            Err(e) => anyhow::bail!("{e}"),
        }
    }

    #[test]
    fn process_accepts_every_registry_name_and_nothing_else() {
        for e in &REGISTRY {
            assert_eq!(process(e.name), Ok(e.estimator), "{}", e.name);
        }
        let err = process("lsq-cubic").unwrap_err();
        assert!(err.contains("invalid value 'lsq-cubic'"), "{err}");
        let listed = format!("[possible values: {}]", ALL_NAMES.replace(',', ", "));
        assert!(err.contains(&listed), "{err}");
    }

    #[test]
    fn montecarlo_accepts_every_registry_name_and_lists_them_for_an_unknown_one() {
        for e in &REGISTRY {
            assert_eq!(montecarlo(e.name).unwrap(), vec![e.estimator], "{}", e.name);
        }
        assert_eq!(montecarlo(&ALL_NAMES).unwrap(), Estimator::ALL.to_vec());
        let err = montecarlo("paper,bogus").unwrap_err().to_string();
        assert_eq!(
            err,
            format!(
                "--estimators: unknown estimator \"bogus\" (known: {})",
                ALL_NAMES.replace(',', ", ")
            )
        );
    }

    #[test]
    fn montecarlo_and_process_accept_the_same_names() {
        // Every name either accepts, the other accepts too; the registry's names and a few near
        // misses.
        let candidates = estimator::names()
            .map(str::to_string)
            .chain(["lsq", "PAPER", "lsq-const-h", "gls2", ""].map(String::from));
        for name in candidates {
            assert_eq!(
                process(&name).is_ok(),
                montecarlo(&name).is_ok(),
                "{name:?}"
            );
        }
        // By default Monte Carlo runs every estimator of the registry.
        let args = ["gyrocompass", "montecarlo"];
        let Ok(Cli {
            command: Command::Montecarlo(m),
        }) = Cli::try_parse_from(args)
        else {
            panic!("montecarlo without arguments parses");
        };
        assert_eq!(
            parse_list("--estimators", &m.estimators).unwrap(),
            Estimator::ALL.to_vec()
        );
    }
}
