//! Number and name formatting of the Markdown report.

/// A figure with four decimals, `-` when missing.
pub(crate) fn f4(x: Option<f64>) -> String {
    x.map_or("-".into(), |v| format!("{v:.4}"))
}

/// A file-name fragment: lower-case ASCII letters and digits joined by `-`.
pub(crate) fn slug(s: &str) -> String {
    s.chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() {
                c.to_ascii_lowercase()
            } else {
                '-'
            }
        })
        .collect::<String>()
        .split('-')
        .filter(|p| !p.is_empty())
        .collect::<Vec<_>>()
        .join("-")
}

/// A probability in percent, with more decimals below 10 %; `-` when missing.
pub(crate) fn pct(x: Option<f64>) -> String {
    match x {
        Some(v) if v == 0.0 || v == 1.0 => format!("{:.0}", 100.0 * v),
        Some(v) if v < 0.1 => format!("{:.2}", 100.0 * v),
        Some(v) => format!("{:.1}", 100.0 * v),
        None => "-".into(),
    }
}
