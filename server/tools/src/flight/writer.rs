//! The replay/record CSV writer: one row per pipeline step.
//!
//! Columns (SI units; [`RECORD_COLUMNS`]): `t`; the input at the centroid `fxc,fyc,fzc,p,q,r`;
//! the commanded pose `x,y,z,psi,theta,phi`; `l1..l6`; the felt cue
//! `fx_felt,fy_felt,fz_felt,p_felt,q_felt,r_felt`; Appendix A's predicted limits
//! `xl_neg,xl_pos,yl_neg,yl_pos,zl_neg,zl_pos`; braking flags `brake_x,brake_y,brake_z` and
//! `limited` (0/1): 35 columns ([`Columns::Standard`]). [`Columns::Diagnostics`] adds 17:
//! the limits braking used `xb_neg … zb_pos` (before the flags), and after them the commanded
//! rates `xdot,ydot,zdot,psidot,thetadot,phidot`, accelerations `xddot,yddot,zddot` and two
//! flags of the feasibility stage (0/1): `scaled` (it scaled the step) and `fallback`
//! (it found no scaled step and set the legs one by one: a defect if it ever shows up).
//!
//! Numbers are written in fixed point with 9 decimals (1 nm, 1 nrad, 1 nm/s²), trailing
//! zeros trimmed (`0.3888132`, `-9.788368`, `0`), rounded exactly as `format!("{v:.9}")`;
//! magnitudes ≥ 9·10⁹ (never produced by the pipeline) fall back to the shortest round-trip
//! form (`number`). Integer arithmetic only, so two runs give identical bytes.
//!
//! A row is first captured as a [`RecordRow`] (plain numbers, `Copy`), so that the pipeline
//! can run on one thread and the formatting on another (`motiond replay`). The writer
//! formats straight into its own large output buffer, one `write_all` per [`BUF_CAP`] bytes,
//! so the inner writer need not be buffered.

mod number;

use std::io::{self, Write};

use motiond_core::pipeline::PipelineOutput;

use number::{write_fixed9, MAX_LEN};

/// Every column, in the order of [`Columns::Diagnostics`].
pub const RECORD_COLUMNS: [&str; 52] = [
    "t", "fxc", "fyc", "fzc", "p", "q", "r", "x", "y", "z", "psi", "theta", "phi", "l1", "l2",
    "l3", "l4", "l5", "l6", "fx_felt", "fy_felt", "fz_felt", "p_felt", "q_felt", "r_felt",
    "xl_neg", "xl_pos", "yl_neg", "yl_pos", "zl_neg", "zl_pos", "xb_neg", "xb_pos", "yb_neg",
    "yb_pos", "zb_neg", "zb_pos", "brake_x", "brake_y", "brake_z", "limited", "xdot", "ydot",
    "zdot", "psidot", "thetadot", "phidot", "xddot", "yddot", "zddot", "scaled", "fallback",
];

/// Numbers before the flags: `t` … `zb_pos`.
const HEAD: usize = 37;
/// Numbers before the flags in [`Columns::Standard`]: `t` … `zl_pos`.
const HEAD_STANDARD: usize = 31;
/// Flags: `brake_x, brake_y, brake_z, limited`.
const FLAGS: usize = 4;
/// Numbers after the flags: `xdot` … `zddot`.
const TAIL: usize = 9;
/// Flags after those numbers: `scaled, fallback` (the feasibility stage's).
const TAIL_FLAGS: usize = 2;

/// Output buffer size, bytes.
pub const BUF_CAP: usize = 1 << 18;

/// Longest row: every number at its longest, a comma each, the flags, the newline.
const ROW_MAX: usize = (HEAD + TAIL) * (MAX_LEN + 1) + (FLAGS + TAIL_FLAGS) * 2 + 1;

/// Which columns a record has.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Columns {
    /// The input, pose, lengths, felt cue, predicted limits and flags (35 columns).
    #[default]
    Standard,
    /// Also the braking limits, the commanded rates and accelerations and the feasibility
    /// stage's flags (52 columns).
    Diagnostics,
}

impl Columns {
    /// The header's column names, in order.
    pub fn names(self) -> Vec<&'static str> {
        match self {
            Columns::Diagnostics => RECORD_COLUMNS.to_vec(),
            Columns::Standard => RECORD_COLUMNS[..HEAD_STANDARD]
                .iter()
                .chain(&RECORD_COLUMNS[HEAD..HEAD + FLAGS])
                .copied()
                .collect(),
        }
    }

    /// Numbers before the flags.
    fn head(self) -> usize {
        match self {
            Columns::Standard => HEAD_STANDARD,
            Columns::Diagnostics => HEAD,
        }
    }
}

/// One row's values in column order, before formatting.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RecordRow {
    head: [f64; HEAD],
    flags: [bool; FLAGS],
    tail: [f64; TAIL],
    tail_flags: [bool; TAIL_FLAGS],
}

impl RecordRow {
    /// The row of the step at time `t`, s.
    pub fn new(t: f64, o: &PipelineOutput) -> RecordRow {
        let c = &o.centroid;
        let f = &o.felt;
        let pose = o.pose.to_array();
        let (pl, bl) = (&o.predicted_limits, &o.braking_limits);
        let mut head = [0.0; HEAD];
        head[0] = t;
        head[1..4].copy_from_slice(&c.specific_force_mps2);
        head[4..7].copy_from_slice(&c.rates_radps);
        head[7..13].copy_from_slice(&pose);
        head[13..19].copy_from_slice(&o.lengths_m);
        head[19..22].copy_from_slice(&f.specific_force_mps2);
        head[22..25].copy_from_slice(&f.rates_radps);
        for k in 0..3 {
            head[25 + 2 * k] = pl.neg[k];
            head[26 + 2 * k] = pl.pos[k];
            head[31 + 2 * k] = bl.neg[k];
            head[32 + 2 * k] = bl.pos[k];
        }
        let [bx, by, bz] = o.flags.braking;
        let mut tail = [0.0; TAIL];
        tail[..6].copy_from_slice(&o.pose_rates);
        tail[6..].copy_from_slice(&o.accel_mps2);
        RecordRow {
            head,
            flags: [bx, by, bz, o.flags.limited()],
            tail,
            tail_flags: [o.flags.feasibility, o.flags.feasibility_fallback],
        }
    }
}

/// One column's last value and where its text was written: held inputs and constant limits
/// repeat from row to row, and copying the previous row's text is cheaper than formatting it
/// again. A new value is formatted straight into the row (formatting it aside and copying it
/// in would reload bytes just stored, which stalls on store forwarding); a repeated one is
/// copied from the previous row, written long enough before to be read at full speed.
#[derive(Debug, Clone, Copy, Default)]
struct Field {
    /// The last value's bits, valid when `written`.
    bits: u64,
    /// Its text's length, bytes.
    len: usize,
    /// Its text's offset in the formatter's buffer.
    at: usize,
    /// Whether `at` holds the text (false after [`RowFormatter::clear`]).
    written: bool,
}

/// Format `v` at `buf[at..]`; returns the new end. `buf` has room for [`MAX_LEN`] bytes at
/// `at` and at `field.at`.
#[inline(always)]
fn put_number(buf: &mut [u8], at: usize, v: f64, field: &mut Field) -> usize {
    if field.written && v.to_bits() == field.bits {
        // A fixed-size copy (cheap), of which the first `len` bytes count.
        let mut text = [0u8; MAX_LEN];
        text.copy_from_slice(&buf[field.at..field.at + MAX_LEN]);
        buf[at..at + MAX_LEN].copy_from_slice(&text);
    } else {
        let Some((out, _)) = buf[at..].split_first_chunk_mut::<MAX_LEN>() else {
            // Unreachable: `push` reserves room for the longest row.
            return at;
        };
        field.len = write_fixed9(out, v);
        field.bits = v.to_bits();
        field.written = true;
    }
    field.at = at;
    at + field.len
}

/// Write `,0` or `,1` per flag at `buf[at..]`; returns the new end.
#[inline(always)]
fn put_flags(buf: &mut [u8], mut at: usize, flags: &[bool]) -> usize {
    for &b in flags {
        buf[at] = b',';
        buf[at + 1] = if b { b'1' } else { b'0' };
        at += 2;
    }
    at
}

/// Formats rows into a growing byte buffer (reused after [`RowFormatter::clear`]), so that
/// rows can be formatted on another thread than the one writing them.
#[derive(Debug)]
pub struct RowFormatter {
    buf: Vec<u8>,
    len: usize,
    fields: [Field; HEAD + TAIL],
    columns: Columns,
}

impl Default for RowFormatter {
    fn default() -> RowFormatter {
        RowFormatter::new(0, Columns::default())
    }
}

impl RowFormatter {
    /// An empty formatter of `columns` with room for `bytes` without growing.
    pub fn new(bytes: usize, columns: Columns) -> RowFormatter {
        RowFormatter {
            buf: vec![0u8; bytes],
            len: 0,
            fields: [Field::default(); HEAD + TAIL],
            columns,
        }
    }

    /// Append one row (`RecordRow::new(t, &output)` for a pipeline step).
    pub fn push(&mut self, row: &RecordRow) {
        if self.len + ROW_MAX > self.buf.len() {
            let grown = (self.len + ROW_MAX).max(2 * self.buf.len());
            self.buf.resize(grown, 0);
        }
        let start = self.len;
        let buf = &mut self.buf[..start + ROW_MAX];
        let (head_fields, tail_fields) = self.fields.split_at_mut(HEAD);
        let head = self.columns.head();
        let mut at = put_number(buf, start, row.head[0], &mut head_fields[0]);
        for (&v, field) in row.head[1..head].iter().zip(&mut head_fields[1..]) {
            buf[at] = b',';
            at = put_number(buf, at + 1, v, field);
        }
        at = put_flags(buf, at, &row.flags);
        if self.columns == Columns::Diagnostics {
            for (&v, field) in row.tail.iter().zip(tail_fields) {
                buf[at] = b',';
                at = put_number(buf, at + 1, v, field);
            }
            at = put_flags(buf, at, &row.tail_flags);
        }
        buf[at] = b'\n';
        self.len = at + 1;
    }

    /// The rows formatted so far.
    pub fn bytes(&self) -> &[u8] {
        &self.buf[..self.len]
    }

    /// Forget the rows, keep the buffer.
    pub fn clear(&mut self) {
        self.len = 0;
        for field in &mut self.fields {
            field.written = false;
        }
    }
}

/// Writes rows of [`RECORD_COLUMNS`].
pub struct RecordWriter<W: Write> {
    out: W,
    rows: RowFormatter,
}

impl<W: Write> RecordWriter<W> {
    /// Write the header of `columns` and return the writer. `out` needs no buffering of its
    /// own.
    pub fn new(out: W, columns: Columns) -> io::Result<RecordWriter<W>> {
        let mut rows = RowFormatter::new(BUF_CAP, columns);
        let header = columns.names().join(",");
        rows.buf[..header.len()].copy_from_slice(header.as_bytes());
        rows.buf[header.len()] = b'\n';
        rows.len = header.len() + 1;
        Ok(RecordWriter { out, rows })
    }

    fn drain(&mut self) -> io::Result<()> {
        self.out.write_all(self.rows.bytes())?;
        self.rows.clear();
        Ok(())
    }

    /// One row (`RecordRow::new(t, &output)` for a pipeline step).
    pub fn write_record(&mut self, row: &RecordRow) -> io::Result<()> {
        if self.rows.len + ROW_MAX > BUF_CAP {
            self.drain()?;
        }
        self.rows.push(row);
        Ok(())
    }

    /// Rows formatted elsewhere, after those written so far.
    pub fn write_formatted(&mut self, rows: &RowFormatter) -> io::Result<()> {
        self.drain()?;
        self.out.write_all(rows.bytes())
    }

    /// Write what is buffered, flush and return the inner writer.
    pub fn finish(mut self) -> io::Result<W> {
        self.drain()?;
        self.out.flush()?;
        Ok(self.out)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn standard_rows_leave_out_the_diagnostic_columns() {
        let mut o = PipelineOutput {
            lengths_m: [3.25; 6],
            accel_mps2: [1.5, 0.0, 0.0],
            ..PipelineOutput::default()
        };
        o.predicted_limits.pos[2] = 0.762;
        o.braking_limits.pos[2] = 0.3048;
        o.flags.braking = [false, true, false];
        let mut w = RecordWriter::new(Vec::new(), Columns::Standard).unwrap();
        w.write_record(&RecordRow::new(1.25, &o)).unwrap();
        let text = String::from_utf8(w.finish().unwrap()).unwrap();
        let lines: Vec<&str> = text.lines().collect();
        let header: Vec<&str> = lines[0].split(',').collect();
        let row: Vec<&str> = lines[1].split(',').collect();
        assert_eq!(header.len(), 35);
        assert_eq!(header, Columns::Standard.names());
        assert_eq!(row.len(), 35);
        assert_eq!(
            &header[30..],
            &["zl_pos", "brake_x", "brake_y", "brake_z", "limited"]
        );
        assert_eq!(&row[30..], &["0.762", "0", "1", "0", "0"]);
        assert_eq!(row[13], "3.25");
        assert!(!header.contains(&"xb_neg") && !header.contains(&"xddot"));
        assert_eq!(Columns::Diagnostics.names().len(), 52);
    }

    #[test]
    fn a_row_has_one_field_per_column() {
        let mut w = RecordWriter::new(Vec::new(), Columns::Diagnostics).unwrap();
        w.write_record(&RecordRow::new(0.002, &PipelineOutput::default()))
            .unwrap();
        let text = String::from_utf8(w.finish().unwrap()).unwrap();
        let lines: Vec<&str> = text.lines().collect();
        assert_eq!(lines.len(), 2);
        assert_eq!(lines[0].split(',').count(), RECORD_COLUMNS.len());
        assert_eq!(lines[1].split(',').count(), RECORD_COLUMNS.len());
        assert!(lines[1].starts_with("0.002,"));
    }

    #[test]
    fn numbers_are_fixed_point_with_nine_decimals_trimmed() {
        let mut o = PipelineOutput {
            lengths_m: [3.331095605, -9.788368, 1e-12, -0.0, 1234.5, 1e10],
            accel_mps2: [-2.2e-9, 0.000976562_5, 0.1 + 0.2],
            ..PipelineOutput::default()
        };
        o.flags.braking = [true, false, true];
        o.flags.feasibility = true;
        let mut w = RecordWriter::new(Vec::new(), Columns::Diagnostics).unwrap();
        w.write_record(&RecordRow::new(75.0083, &o)).unwrap();
        let text = String::from_utf8(w.finish().unwrap()).unwrap();
        let row: Vec<&str> = text.lines().nth(1).unwrap().split(',').collect();
        assert_eq!(row.len(), RECORD_COLUMNS.len());
        assert_eq!(row[0], "75.0083");
        assert_eq!(
            &row[13..19],
            &[
                "3.331095605",
                "-9.788368",
                "0",
                "0",
                "1234.5",
                "10000000000.0"
            ]
        );
        // `limited` counts the feasibility stage.
        assert_eq!(&row[37..41], &["1", "0", "1", "1"]);
        assert_eq!(&row[47..50], &["-0.000000002", "0.000976562", "0.3"]);
        assert_eq!(&row[50..], &["1", "0"]);
    }

    #[test]
    fn repeated_and_changing_values_keep_their_text() {
        let mut f = RowFormatter::new(0, Columns::Diagnostics);
        let values = [1.5, 1.5, -0.0, 0.0, -2e-9, -2e-9, f64::NAN, 7.0, 7.0, 0.0];
        for &v in &values {
            let mut o = PipelineOutput::default();
            o.centroid.rates_radps[2] = v;
            o.accel_mps2[2] = -v;
            f.push(&RecordRow::new(0.0, &o));
        }
        let text = std::str::from_utf8(f.bytes()).unwrap();
        let got: Vec<(&str, &str)> = text
            .lines()
            .map(|l| {
                let row: Vec<&str> = l.split(',').collect();
                (row[6], row[49])
            })
            .collect();
        let want = [
            ("1.5", "-1.5"),
            ("1.5", "-1.5"),
            ("0", "0"),
            ("0", "0"),
            ("-0.000000002", "0.000000002"),
            ("-0.000000002", "0.000000002"),
            ("NaN", "NaN"),
            ("7", "-7"),
            ("7", "-7"),
            ("0", "0"),
        ];
        assert_eq!(got, want);
    }

    #[test]
    fn many_rows_cross_the_buffer_boundary_intact() {
        let mut w = RecordWriter::new(Vec::new(), Columns::Diagnostics).unwrap();
        let rows = 4 * BUF_CAP / 100;
        for k in 0..rows {
            let mut o = PipelineOutput::default();
            o.pose_rates[0] = -(k as f64) * 1e-3;
            w.write_record(&RecordRow::new(k as f64 * 0.002, &o))
                .unwrap();
        }
        let text = String::from_utf8(w.finish().unwrap()).unwrap();
        assert!(text.len() > 2 * BUF_CAP);
        // The same rows formatted apart, written in between, give the same bytes.
        let mut w2 = RecordWriter::new(Vec::new(), Columns::Diagnostics).unwrap();
        let mut apart = RowFormatter::new(0, Columns::Diagnostics);
        for k in 0..rows {
            let mut o = PipelineOutput::default();
            o.pose_rates[0] = -(k as f64) * 1e-3;
            let row = RecordRow::new(k as f64 * 0.002, &o);
            if k % 3 == 1 {
                apart.push(&row);
                w2.write_formatted(&apart).unwrap();
                apart.clear();
            } else {
                w2.write_record(&row).unwrap();
            }
        }
        assert_eq!(w2.finish().unwrap(), text.as_bytes());
        let lines: Vec<&str> = text.lines().collect();
        assert_eq!(lines.len(), rows + 1);
        for (k, line) in lines[1..].iter().enumerate() {
            let fields: Vec<f64> = line.split(',').map(|v| v.parse().unwrap()).collect();
            assert_eq!(fields.len(), RECORD_COLUMNS.len());
            assert!((fields[0] - k as f64 * 0.002).abs() < 1e-9);
            assert!((fields[41] + k as f64 * 1e-3).abs() < 1e-9);
        }
    }
}
