//! Gain validation: Hurwitz gain polynomials (the test itself is
//! [`flexjoint_analysis::hurwitz`]) and the high-gain parameter ε.

use flexjoint_analysis::{hurwitz, polynomial_roots};
use flexjoint_core::Error;

/// `[c₁, …]` and the roots, for messages: `s² + 3 s + 2 (roots -1, -2)`.
pub(crate) fn describe_polynomial(coeffs: &[f64]) -> String {
    let n = coeffs.len();
    let mut s = format!("s{}", superscript(n));
    for (k, c) in coeffs.iter().enumerate() {
        let p = n - k - 1;
        let sign = if *c < 0.0 { '-' } else { '+' };
        let term = match p {
            0 => String::new(),
            1 => " s".to_owned(),
            _ => format!(" s{}", superscript(p)),
        };
        s.push_str(&format!(" {sign} {}{term}", c.abs()));
    }
    let roots: Vec<String> = polynomial_roots(coeffs)
        .iter()
        .map(|z| {
            let re = round4(z.re);
            let im = round4(z.im);
            if im == 0.0 {
                format!("{re}")
            } else if im > 0.0 {
                format!("{re}+{im}i")
            } else {
                format!("{re}-{}i", -im)
            }
        })
        .collect();
    format!("{s} (roots {})", roots.join(", "))
}

fn round4(x: f64) -> f64 {
    let r = (x * 1e4).round() / 1e4;
    if r == 0.0 {
        0.0
    } else {
        r
    }
}

fn superscript(n: usize) -> &'static str {
    match n {
        0 => "⁰",
        1 => "",
        2 => "²",
        3 => "³",
        4 => "⁴",
        _ => "ⁿ",
    }
}

/// Checks that `coeffs` has `len` entries and that the monic polynomial is
/// Hurwitz; `key` names the setting in the error.
///
/// # Errors
/// [`Error::Invalid`] with the polynomial, its roots and the rule.
pub(crate) fn check_hurwitz(key: &str, coeffs: &[f64], len: usize) -> Result<(), Error> {
    if coeffs.len() != len {
        return Err(Error::Invalid(format!(
            "{key}: expected {len} gains (the coefficients of a monic polynomial of degree \
             {len}), got {}",
            coeffs.len()
        )));
    }
    if !hurwitz(coeffs) {
        let rule = if len == 2 {
            "both gains must be positive"
        } else {
            "the Routh-Hurwitz conditions are b1 > 0, b3 > 0 and b1 b2 > b3"
        };
        return Err(Error::Invalid(format!(
            "{key} = {coeffs:?}: {} is not Hurwitz ({rule})",
            describe_polynomial(coeffs)
        )));
    }
    Ok(())
}

/// Checks per-joint ε values: one value for every joint or one per joint,
/// each finite and positive; returns them expanded to `dof` entries.
///
/// # Errors
/// [`Error::InvalidParameter`] for `ε ≤ 0` or a non-finite value,
/// [`Error::Invalid`] for a wrong count.
pub(crate) fn check_epsilon(epsilon: &[f64], dof: usize) -> Result<Vec<f64>, Error> {
    let eps = match epsilon.len() {
        1 => vec![epsilon[0]; dof],
        l if l == dof => epsilon.to_vec(),
        l => {
            return Err(Error::Invalid(format!(
                "observer.epsilon: expected 1 value or {dof} (one per joint), got {l}"
            )))
        }
    };
    for &e in &eps {
        if !(e.is_finite() && e > 0.0) {
            return Err(Error::InvalidParameter {
                name: "observer.epsilon".to_owned(),
                value: e,
                reason: "the high-gain parameter must be a finite number ε > 0".to_owned(),
            });
        }
    }
    Ok(eps)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn messages_name_the_polynomial_and_roots() {
        let e = check_hurwitz("observer.beta", &[1.0, 1.0, 2.0], 3).unwrap_err();
        let m = e.to_string();
        assert!(
            m.contains("observer.beta") && m.contains("s³ + 1 s² + 1 s + 2"),
            "{m}"
        );
        assert!(m.contains("not Hurwitz") && m.contains("roots"), "{m}");
        let e = check_epsilon(&[0.0], 3).unwrap_err().to_string();
        assert!(
            e.contains("observer.epsilon = 0") && e.contains("ε > 0"),
            "{e}"
        );
        assert!(check_epsilon(&[0.1, 0.2], 3).is_err());
        assert_eq!(check_epsilon(&[0.1], 2).unwrap(), vec![0.1, 0.1]);
        assert_eq!(
            describe_polynomial(&[3.0, 2.0]),
            "s² + 3 s + 2 (roots -1, -2)"
        );
    }
}
