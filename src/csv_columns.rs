//! Reading CSV rows by column name: the shared part of the probe-point and
//! reference-value readers (each words its own errors with file:line).

/// The index of each of `names` in a header row (case-insensitive), or the
/// first name that is missing.
pub fn header_indices<'a, const N: usize>(
    fields: &[&str],
    names: [&'a str; N],
) -> Result<[usize; N], &'a str> {
    let mut idx = [0usize; N];
    for (k, name) in names.iter().enumerate() {
        idx[k] = fields
            .iter()
            .position(|f| f.eq_ignore_ascii_case(name))
            .ok_or(*name)?;
    }
    Ok(idx)
}

/// A field as a finite number, or None.
pub fn finite(field: &str) -> Option<f32> {
    field.parse::<f32>().ok().filter(|x| x.is_finite())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn finds_columns_in_any_order_and_names_the_missing_one() {
        assert_eq!(header_indices(&["Y", "x", "note"], ["x", "y"]), Ok([1, 0]));
        assert_eq!(header_indices(&["x"], ["x", "z"]), Err("z"));
        assert_eq!(finite("1e3"), Some(1000.0));
        assert_eq!(finite("nan"), None);
        assert_eq!(finite("1e39"), None);
    }
}
