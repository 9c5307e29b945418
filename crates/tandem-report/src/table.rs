//! CSV tables on the `csv` crate: serde rows under an explicit header (written even when
//! there is no row), numbers formatted as the reports print them.

use crate::ReportError;
use serde::{Serialize, Serializer};

/// A number written with `D` decimals (`{:.D}`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Fixed<const D: usize>(pub f64);

impl<const D: usize> Serialize for Fixed<D> {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.collect_str(&format_args!("{:.*}", D, self.0))
    }
}

/// A number in its shortest round-trip form (`{}`: `2`, `0.1`, `1.5e-7` is `0.00000015`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Num(pub f64);

impl Serialize for Num {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.collect_str(&self.0)
    }
}

/// A number with `D` significant digits, in fixed-point notation with trailing zeros
/// trimmed ([`sig`]): `5.1610000000000005` is `5.161` with `D` ≥ 4, `2.0` is `2`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sig<const D: usize>(pub f64);

impl<const D: usize> Serialize for Sig<D> {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.collect_str(&sig(self.0, D))
    }
}

/// `v` rounded to `digits` significant digits (at least 1), fixed-point (no exponent), with
/// the trailing zeros of its decimals kept: `sig_fixed(0.12, 3)` is `0.120`. Integer digits
/// beyond `digits` are written as they are (`sig_fixed(12345.6, 3)` is `12346`); `NaN`,
/// `inf` and `-inf` as such.
pub fn sig_fixed(v: f64, digits: usize) -> String {
    if !v.is_finite() {
        return format!("{v}");
    }
    if v == 0.0 {
        return if digits > 1 {
            format!("{:.*}", digits - 1, 0.0)
        } else {
            "0".into()
        };
    }
    let digits = digits.max(1);
    // The decimal exponent after rounding to `digits` (Rust's `{:e}` rounds exactly).
    let e = format!("{:.*e}", digits - 1, v);
    let exp: i64 = e
        .rsplit_once('e')
        .and_then(|(_, x)| x.parse().ok())
        .unwrap_or(0);
    let decimals = (digits as i64 - 1 - exp).max(0) as usize;
    let s = format!("{v:.decimals$}");
    if s.trim_start_matches('-')
        .chars()
        .all(|c| c == '0' || c == '.')
    {
        s.trim_start_matches('-').to_string()
    } else {
        s
    }
}

/// [`sig_fixed`] with the trailing zeros of the decimals (and a bare `.`) trimmed:
/// `sig(5.1610000000000005, 6)` is `5.161`, `sig(1.0, 4)` is `1`.
pub fn sig(v: f64, digits: usize) -> String {
    let s = sig_fixed(v, digits);
    if s.contains('.') && v.is_finite() {
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        s
    }
}

/// A p-value as papers write it: `< 0.001`, else three decimals (`0.031`, `1.000`).
pub fn p_value(p: f64) -> String {
    if p < 0.001 {
        "< 0.001".into()
    } else {
        format!("{p:.3}")
    }
}

/// A CSV table being written: the header first, then one serde row per [`CsvTable::row`];
/// every row must have as many fields as the header.
pub struct CsvTable {
    writer: csv::Writer<Vec<u8>>,
}

impl CsvTable {
    /// A table with these column names.
    pub fn new<I, S>(header: I) -> Result<CsvTable, ReportError>
    where
        I: IntoIterator<Item = S>,
        S: AsRef<[u8]>,
    {
        let mut writer = csv::WriterBuilder::new()
            .has_headers(false)
            .from_writer(Vec::new());
        writer.write_record(header)?;
        Ok(CsvTable { writer })
    }

    /// Appends one row: a struct, a tuple or a sequence of plain values (`None` is empty).
    pub fn row<T: Serialize>(&mut self, row: &T) -> Result<(), ReportError> {
        Ok(self.writer.serialize(row)?)
    }

    /// Appends one row of already formatted fields.
    pub fn record<I, S>(&mut self, fields: I) -> Result<(), ReportError>
    where
        I: IntoIterator<Item = S>,
        S: AsRef<[u8]>,
    {
        Ok(self.writer.write_record(fields)?)
    }

    /// The table's text.
    pub fn finish(self) -> Result<String, ReportError> {
        let bytes = self
            .writer
            .into_inner()
            .map_err(|e| ReportError::CsvBuffer(e.error().to_string()))?;
        Ok(String::from_utf8(bytes)?)
    }
}

/// The header a serde row writes for itself (its field names), to check a table's header
/// against its row type in tests.
pub fn header_of<T: Serialize>(row: &T) -> Result<String, ReportError> {
    let mut w = csv::Writer::from_writer(Vec::new());
    w.serialize(row)?;
    let text = String::from_utf8(
        w.into_inner()
            .map_err(|e| ReportError::CsvBuffer(e.error().to_string()))?,
    )?;
    Ok(text.lines().next().unwrap_or_default().to_string())
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;

    #[derive(Serialize)]
    struct Row<'a> {
        name: &'a str,
        x: Fixed<2>,
        y: Option<Num>,
        ok: bool,
    }

    #[test]
    fn rows_are_quoted_formatted_and_checked() {
        let mut t = CsvTable::new(["name", "x", "y", "ok"]).unwrap();
        let row = Row {
            name: "a,\"b\"",
            x: Fixed(1.0),
            y: None,
            ok: true,
        };
        t.row(&row).unwrap();
        t.row(&(("c", Fixed::<2>(0.125)), [Some(Num(2.0))], false))
            .unwrap();
        assert_eq!(
            t.finish().unwrap(),
            "name,x,y,ok\n\"a,\"\"b\"\"\",1.00,,true\nc,0.12,2,false\n"
        );
        assert_eq!(header_of(&row).unwrap(), "name,x,y,ok");
        // A struct followed by a variable number of columns, as the study tables write.
        let mut wide = CsvTable::new(["name", "x", "y", "ok", "m1", "m2"]).unwrap();
        wide.row(&(&row, vec![(Some(Num(0.5)), None::<Num>)]))
            .unwrap();
        assert_eq!(
            wide.finish().unwrap(),
            "name,x,y,ok,m1,m2\n\"a,\"\"b\"\"\",1.00,,true,0.5,\n"
        );
        let mut short = CsvTable::new(["a", "b", "c"]).unwrap();
        assert!(short.row(&("too", "few")).is_err());
    }

    #[test]
    fn significant_digits() {
        assert_eq!(sig(5.1610000000000005, 6), "5.161");
        assert_eq!(sig(1.0, 4), "1");
        assert_eq!(sig(0.0, 4), "0");
        assert_eq!(sig(-0.000_123_456, 3), "-0.000123");
        assert_eq!(sig(12345.6, 3), "12346");
        assert_eq!(sig(9.9996, 4), "10");
        assert_eq!(sig_fixed(9.9996, 4), "10.00");
        assert_eq!(sig_fixed(0.12, 3), "0.120");
        assert_eq!(sig_fixed(2.0, 4), "2.000");
        assert_eq!(sig_fixed(-0.00001, 1), "-0.00001");
        assert_eq!(sig_fixed(-0.0, 3), "0.00");
        assert_eq!(sig(f64::NAN, 3), "NaN");
        assert_eq!(sig(1.5e-7, 2), "0.00000015");
        assert_eq!(p_value(0.0004), "< 0.001");
        assert_eq!(p_value(0.03125), "0.031");
        let mut t = CsvTable::new(["x"]).unwrap();
        t.row(&[Sig::<6>(0.1 + 0.2)]).unwrap();
        assert_eq!(t.finish().unwrap(), "x\n0.3\n");
    }

    #[test]
    fn an_empty_table_keeps_its_header() {
        let t = CsvTable::new(["a", "b"]).unwrap();
        assert_eq!(t.finish().unwrap(), "a,b\n");
    }
}
