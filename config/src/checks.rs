//! The checks every config section's `validate` shares, each failing with one line that names the key.

/// Every count of `pairs` is at least 1.
pub fn at_least_one(section: &str, pairs: &[(&str, usize)]) -> Result<(), String> {
    match pairs.iter().find(|(_, v)| *v == 0) {
        Some((k, _)) => Err(format!("invalid setting {section}.{k}: must be at least 1")),
        None => Ok(()),
    }
}

/// Every value of `pairs` is a finite number above 0.
pub fn positive(section: &str, pairs: &[(&str, f64)]) -> Result<(), String> {
    match pairs.iter().find(|(_, v)| !(v.is_finite() && *v > 0.0)) {
        Some((k, v)) => Err(format!("invalid setting {section}.{k}: must be > 0, got {v}")),
        None => Ok(()),
    }
}

/// Every value of `pairs` lies in (0, 1] (a discount or a Polyak rate).
pub fn in_unit(section: &str, pairs: &[(&str, f64)]) -> Result<(), String> {
    match pairs.iter().find(|(_, v)| !(*v > 0.0 && *v <= 1.0)) {
        Some((k, v)) => Err(format!("invalid setting {section}.{k}: must be in (0, 1], got {v}")),
        None => Ok(()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_first_bad_key_is_named() {
        assert_eq!(at_least_one("run", &[("a", 1), ("b", 0), ("c", 0)]).unwrap_err(), "invalid setting run.b: must be at least 1");
        assert!(at_least_one("run", &[("a", 1)]).is_ok());
        assert_eq!(positive("x", &[("lr", f64::NAN)]).unwrap_err(), "invalid setting x.lr: must be > 0, got NaN");
        assert!(positive("x", &[("lr", 1e-3)]).is_ok());
        assert_eq!(in_unit("s", &[("gamma", 1.5)]).unwrap_err(), "invalid setting s.gamma: must be in (0, 1], got 1.5");
        assert!(in_unit("s", &[("gamma", 1.0), ("tau", 0.005)]).is_ok());
    }
}
