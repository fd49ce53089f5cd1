//! Parsing and validation of command-line values: number lists such as
//! `--q=-0.5,1`, counts such as `--samples 100`, and robot files.

use std::path::Path;

use flexjoint_model::Robot;
use nalgebra::DVector;

use crate::error::CliError;

/// Parses a comma-separated list of finite numbers given to `option`
/// (e.g. `"--q"`). Spaces around the numbers are allowed; an empty string
/// is the empty list.
///
/// # Errors
/// [`CliError::Input`] naming the option, the whole list and the offending
/// entry: an empty entry, a non-number, or a NaN or infinite value
/// (including overflowing literals such as `1e400`).
pub fn parse_list(option: &str, text: &str) -> Result<Vec<f64>, CliError> {
    if text.trim().is_empty() {
        return Ok(Vec::new());
    }
    let mut values = Vec::new();
    for (k, item) in text.split(',').enumerate() {
        let item = item.trim();
        let pos = k + 1;
        if item.is_empty() {
            return Err(CliError::Input(format!(
                "{option}={text}: value {pos} is empty (expected comma-separated numbers)"
            )));
        }
        let x: f64 = item.parse().map_err(|_| {
            CliError::Input(format!(
                "{option}={text}: value {pos} '{item}' is not a number"
            ))
        })?;
        if !x.is_finite() {
            return Err(CliError::Input(format!(
                "{option}={text}: value {pos} '{item}' is not finite"
            )));
        }
        values.push(x);
    }
    Ok(values)
}

/// Parses `option`'s list and checks that it has one value per joint;
/// `None` (option not given) is the zero vector.
///
/// # Errors
/// As [`parse_list`], and [`CliError::Input`] naming the option, the list,
/// the file and its joints when the number of values is not `joints.len()`.
pub fn joint_vector(
    option: &str,
    text: Option<&str>,
    joints: &[&str],
    file: &Path,
) -> Result<DVector<f64>, CliError> {
    let n = joints.len();
    let Some(text) = text else {
        return Ok(DVector::zeros(n));
    };
    let values = parse_list(option, text)?;
    if values.len() != n {
        // at most 12 names, so that the message stays one readable line
        let names = match joints {
            [] => "none".to_owned(),
            [first @ .., _] if joints.len() > 12 => {
                format!("{},…,{}", first[..10].join(","), joints[joints.len() - 1])
            }
            _ => joints.join(","),
        };
        return Err(CliError::Input(format!(
            "{option}={text}: expected {n} values (one per joint of {}: {names}), got {}",
            file.display(),
            values.len()
        )));
    }
    Ok(DVector::from_vec(values))
}

/// Parses a positive count given to `option` (e.g. `--samples`).
///
/// # Errors
/// [`CliError::Input`] naming the option and the value when it is not a
/// whole number of at least 1.
pub fn parse_count(option: &str, text: &str) -> Result<usize, CliError> {
    match text.trim().parse::<usize>() {
        Ok(n) if n >= 1 => Ok(n),
        Ok(_) => Err(CliError::Input(format!(
            "{option} {text}: must be at least 1"
        ))),
        Err(_) => Err(CliError::Input(format!(
            "{option} {text}: not a whole number (expected a count of at least 1)"
        ))),
    }
}

/// How a robot is loaded: `--repair-inertia` and `--strict`.
#[derive(Debug, Clone, Copy, Default, clap::Args)]
pub struct LoadFlags {
    /// Project link inertias that are not physically valid (a negative
    /// principal moment, a triangle violation, a massless link with
    /// inertia) onto the nearest valid ones instead of refusing them; each
    /// repair is a warning on stderr.
    #[arg(long)]
    pub repair_inertia: bool,
    /// Treat warnings of the loader (repaired inertias, massless moving
    /// links) as errors (exit 2).
    #[arg(long)]
    pub strict: bool,
}

/// Reads a robot TOML file or a URDF with [`Robot::from_file_with`] and
/// prints the loader's warnings on stderr, one line `warning: ...` each
/// (or, with `--strict`, fails on the first).
///
/// # Errors
/// [`CliError::Input`] with the loader's one-line message, which names the
/// file and the element at fault, or the first warning under `--strict`.
pub fn load_robot(path: &Path, flags: LoadFlags) -> Result<Robot, CliError> {
    let options = flexjoint_model::LoadOptions {
        repair_inertia: flags.repair_inertia,
    };
    let robot = Robot::from_file_with(path, options).map_err(|e| CliError::Input(e.to_string()))?;
    report_warnings(robot.model.warnings(), flags.strict)?;
    Ok(robot)
}

/// Prints `warnings` on stderr, one line `warning: ...` each; with
/// `strict`, returns the first as an error instead.
///
/// # Errors
/// [`CliError::Input`] `... (a warning; --strict makes it an error)`.
pub fn report_warnings(warnings: &[String], strict: bool) -> Result<(), CliError> {
    if strict {
        if let Some(w) = warnings.first() {
            return Err(CliError::Input(format!(
                "{w} (a warning; --strict makes it an error)"
            )));
        }
    }
    for w in warnings {
        eprintln!("warning: {}", CliError::Input(w.clone()));
    }
    Ok(())
}

/// True when `path` is read as a robot TOML file rather than a URDF, by the
/// same rule as [`Robot::from_file`] (a URDF has the `.urdf` extension or
/// starts with `<`).
#[must_use]
pub fn is_robot_toml(path: &Path) -> bool {
    if path
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("urdf"))
    {
        return false;
    }
    flexjoint_model::read_input_file(path, "robot file")
        .is_ok_and(|t| !t.trim_start().starts_with('<'))
}

/// Checks an output directory given to `option` (e.g. `"--out"`) before
/// any work: creates it if needed and writes and removes a probe file in
/// it, so that a run does not compute for hours to fail on its outputs.
///
/// # Errors
/// [`CliError::Input`] naming the option and the path when it exists and
/// is not a directory, cannot be created, or is not writable.
pub fn prepare_out_dir(option: &str, path: &Path) -> Result<(), CliError> {
    let bad = |what: String| CliError::Input(format!("{option} {}: {what}", path.display()));
    match std::fs::metadata(path) {
        Ok(m) if !m.is_dir() => {
            return Err(bad(
                "exists and is not a directory (expected an output directory)".to_owned(),
            ))
        }
        Ok(_) => {}
        Err(_) => {
            std::fs::create_dir_all(path)
                .map_err(|e| bad(format!("cannot create the output directory: {e}")))?;
        }
    }
    let probe = path.join(format!(".flexjoint-write-probe-{}", std::process::id()));
    std::fs::File::create(&probe)
        .map_err(|e| bad(format!("cannot write into the output directory: {e}")))?;
    let _ = std::fs::remove_file(&probe);
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_lists_with_signs_spaces_and_exponents() {
        assert_eq!(parse_list("--q", "-0.5,1").unwrap(), vec![-0.5, 1.0]);
        assert_eq!(
            parse_list("--q", " 1e-3 , +2,-3E2").unwrap(),
            vec![1e-3, 2.0, -300.0]
        );
        assert_eq!(parse_list("--q", "0").unwrap(), vec![0.0]);
        assert!(parse_list("--q", "").unwrap().is_empty());
        assert!(parse_list("--q", "  ").unwrap().is_empty());
    }

    #[test]
    fn rejects_non_numbers_and_names_option_and_value() {
        let e = parse_list("--q", "1,x").unwrap_err().to_string();
        assert!(
            e.contains("--q") && e.contains("'x'") && e.contains("1,x"),
            "{e}"
        );
        let e = parse_list("--v", "1,,2").unwrap_err().to_string();
        assert!(e.contains("--v") && e.contains("value 2 is empty"), "{e}");
        let e = parse_list("--a", "1,").unwrap_err().to_string();
        assert!(e.contains("value 2 is empty"), "{e}");
        assert!(parse_list("--q", "0x10").is_err());
        assert!(parse_list("--q", "1;2").is_err());
    }

    #[test]
    fn rejects_nan_and_infinity() {
        for bad in ["nan", "NaN", "inf", "-inf", "infinity", "1e400"] {
            let e = parse_list("--a", &format!("0,{bad}"))
                .unwrap_err()
                .to_string();
            assert!(
                e.contains("--a") && e.contains(bad) && e.contains("not finite"),
                "{e}"
            );
        }
    }

    #[test]
    fn checks_the_number_of_values() {
        let file = Path::new("arm.urdf");
        let joints = ["j1", "j2"];
        let q = joint_vector("--q", Some("0.1,-0.2"), &joints, file).unwrap();
        assert_eq!(q.as_slice(), &[0.1, -0.2]);
        assert_eq!(
            joint_vector("--v", None, &joints, file).unwrap(),
            DVector::zeros(2)
        );
        let e = joint_vector("--q", Some("1,2,3"), &joints, file)
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("--q=1,2,3")
                && e.contains("expected 2")
                && e.contains("got 3")
                && e.contains("arm.urdf"),
            "{e}"
        );
        assert!(joint_vector("--q", Some(""), &joints, file).is_err());
        assert_eq!(joint_vector("--q", Some(""), &[], file).unwrap().len(), 0);
    }

    #[test]
    fn output_directories_are_checked_before_any_work() {
        let d = std::env::temp_dir().join(format!("flexjoint-out-{}", std::process::id()));
        let fresh = d.join("a/b");
        prepare_out_dir("--out", &fresh).unwrap();
        assert!(fresh.is_dir());
        assert_eq!(
            std::fs::read_dir(&fresh).unwrap().count(),
            0,
            "probe removed"
        );
        let file = d.join("file");
        std::fs::write(&file, "x").unwrap();
        let e = prepare_out_dir("--out", &file).unwrap_err().to_string();
        assert!(e.contains("--out") && e.contains("not a directory"), "{e}");
        let _ = std::fs::remove_dir_all(&d);
    }

    #[test]
    fn parses_counts() {
        assert_eq!(parse_count("--samples", "10").unwrap(), 10);
        assert!(parse_count("--samples", "0")
            .unwrap_err()
            .to_string()
            .contains("at least 1"));
        let e = parse_count("--samples", "ten").unwrap_err().to_string();
        assert!(e.contains("--samples") && e.contains("ten"), "{e}");
        assert!(parse_count("--samples", "-3").is_err());
    }
}
