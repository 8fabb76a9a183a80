//! Streaming rows of `trajectories.csv`, reading only the columns the plots need.

use std::io::BufRead;

use anyhow::{Context, Result};

use crate::commands::BadInput;

/// The columns a row is read for: time, robot, position, and the reference point if any.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Row {
    pub t: f64,
    pub robot: usize,
    pub x: f64,
    pub y: f64,
    /// `None` when the robot had no reference at that tick (parking), and in older runs
    /// whose CSV has no `ref_x,ref_y` columns.
    pub reference: Option<[f64; 2]>,
}

/// The columns read, in the order of `Slots`.
const T: usize = 0;
const ROBOT: usize = 1;
const X: usize = 2;
const Y: usize = 3;
const REF_X: usize = 4;
const REF_Y: usize = 5;
const NAMES: [&str; 6] = ["t", "robot", "x", "y", "ref_x", "ref_y"];
/// A column that is not read.
const SKIP: u8 = u8::MAX;

pub struct Rows<R> {
    input: R,
    /// What the messages call the file.
    name: String,
    /// For each column of the file, which of `NAMES` it is (or `SKIP`).
    slots: Vec<u8>,
    has_reference: bool,
    line: u64,
    buf: Vec<u8>,
    /// The previous row's time, as text and as read: rows of one tick share it, so it is
    /// parsed once a tick.
    t_text: String,
    t: f64,
}

impl<R: BufRead> Rows<R> {
    /// Reads the header. Bad input: an empty file, a header without `t,robot,x,y`.
    pub fn new(mut input: R, name: &str) -> Result<Self> {
        let mut buf = Vec::new();
        input
            .read_until(b'\n', &mut buf)
            .with_context(|| format!("cannot read {name}"))?;
        let header = String::from_utf8_lossy(trim_eol(&buf)).into_owned();
        if header.is_empty() {
            return Err(BadInput(format!("{name} is empty (no header line)")).into());
        }
        let names: Vec<&str> = header.split(',').map(str::trim).collect();
        let find = |col: &str| names.iter().position(|n| *n == col);
        for col in &NAMES[..4] {
            if find(col).is_none() {
                return Err(BadInput(format!(
                    "{name} line 1: the header has no column `{col}` (header: {header})"
                ))
                .into());
            }
        }
        let has_reference = find("ref_x").is_some() && find("ref_y").is_some();
        let wanted = if has_reference {
            &NAMES[..]
        } else {
            &NAMES[..4]
        };
        let slots = names
            .iter()
            .map(|n| wanted.iter().position(|w| w == n).map_or(SKIP, |i| i as u8))
            .collect();
        Ok(Self {
            input,
            name: name.to_owned(),
            slots,
            has_reference,
            line: 1,
            buf,
            // No field holds a newline: the first row's time is always read.
            t_text: "\n".into(),
            t: f64::NAN,
        })
    }

    /// The line number of the row last returned.
    pub fn line(&self) -> u64 {
        self.line
    }

    /// The next row; `None` at the end. Blank lines are skipped.
    pub fn next_row(&mut self) -> Result<Option<Row>> {
        loop {
            self.buf.clear();
            let n = self
                .input
                .read_until(b'\n', &mut self.buf)
                .with_context(|| format!("cannot read {}", self.name))?;
            if n == 0 {
                return Ok(None);
            }
            self.line += 1;
            if !trim_eol(&self.buf).is_empty() {
                return self.parse().map(Some);
            }
        }
    }

    fn parse(&mut self) -> Result<Row> {
        let line = std::str::from_utf8(trim_eol(&self.buf))
            .map_err(|_| self.bad("not UTF-8 text".into()))?;
        // One pass over the bytes (str::split's searcher costs more than the parsing here).
        let mut got = [""; 6];
        let (mut count, mut start) = (0, 0);
        let slots = &self.slots;
        let mut field = |start: usize, end: usize, count: usize| {
            if let Some(&slot) = slots.get(count) {
                if slot != SKIP {
                    // Commas are ASCII: both ends are character boundaries.
                    got[slot as usize] = &line[start..end];
                }
            }
        };
        for (i, b) in line.bytes().enumerate() {
            if b == b',' {
                field(start, i, count);
                count += 1;
                start = i + 1;
            }
        }
        field(start, line.len(), count);
        let count = count + 1;
        if count != self.slots.len() {
            let fields = self.slots.len();
            return Err(self.bad(format!("{count} fields where the header has {fields}")));
        }
        let number = |slot: usize| -> Result<f64> {
            let field = got[slot];
            field
                .parse::<f64>()
                .or_else(|_| field.trim().parse::<f64>())
                .map_err(|_| {
                    let col = NAMES[slot];
                    self.bad(format!("column {col}: `{}` is not a number", field.trim()))
                })
        };
        let robot = got[ROBOT].trim().parse::<usize>().map_err(|_| {
            self.bad(format!(
                "column robot: `{}` is not a robot id",
                got[ROBOT].trim()
            ))
        })?;
        // Both empty: no reference at this tick.
        let reference = if !self.has_reference || (got[REF_X].is_empty() && got[REF_Y].is_empty()) {
            None
        } else {
            Some([number(REF_X)?, number(REF_Y)?]).filter(|r| r[0].is_finite() && r[1].is_finite())
        };
        let (x, y) = (number(X)?, number(Y)?);
        if got[T] != self.t_text {
            let t = number(T)?;
            self.t_text.clear();
            self.t_text.push_str(got[T]);
            self.t = t;
        }
        Ok(Row {
            t: self.t,
            robot,
            x,
            y,
            reference,
        })
    }

    fn bad(&self, what: String) -> anyhow::Error {
        BadInput(format!("{} line {}: {what}", self.name, self.line)).into()
    }
}

fn trim_eol(line: &[u8]) -> &[u8] {
    let line = line.strip_suffix(b"\n").unwrap_or(line);
    line.strip_suffix(b"\r").unwrap_or(line)
}

#[cfg(test)]
mod tests {
    use super::*;

    const HEADER: &str = "t,robot,x,y,theta,v,omega,cmd_v,cmd_omega,ref_x,ref_y\n";

    fn rows(text: &str) -> Result<Vec<Row>> {
        let mut rows = Rows::new(text.as_bytes(), "trajectories.csv")?;
        let mut out = Vec::new();
        while let Some(row) = rows.next_row()? {
            out.push(row);
        }
        Ok(out)
    }

    fn error(text: &str) -> String {
        let e = rows(text).unwrap_err();
        assert!(e.is::<BadInput>(), "{e:#}");
        format!("{e:#}")
    }

    #[test]
    fn reads_rows_with_and_without_a_reference() {
        let text = format!(
            "{HEADER}0.000,0,1.5,-2,0,0,0,0,0,1.25,-2.5\n0.000,1,3,4,0,0,0,0,0,,\r\n\n0.020,0,1.6,-2,0,0,0,0,0,,\n"
        );
        let r = rows(&text).unwrap();
        assert_eq!(r.len(), 3);
        assert_eq!(
            r[0],
            Row {
                t: 0.0,
                robot: 0,
                x: 1.5,
                y: -2.0,
                reference: Some([1.25, -2.5])
            }
        );
        assert_eq!(r[1].reference, None);
        assert_eq!((r[1].robot, r[1].x, r[1].y), (1, 3.0, 4.0));
        assert_eq!(r[2].t, 0.02);
    }

    #[test]
    fn older_files_without_reference_columns_are_read() {
        let r = rows("t,robot,x,y,theta,v,omega,cmd_v,cmd_omega\n0.5,2,1,2,0,0,0,0,0\n").unwrap();
        assert_eq!(
            r[0],
            Row {
                t: 0.5,
                robot: 2,
                x: 1.0,
                y: 2.0,
                reference: None
            }
        );
    }

    #[test]
    fn malformed_input_names_the_line_and_the_problem() {
        let m = error(&format!(
            "{HEADER}0,0,1,2,0,0,0,0,0,,\n0,1,abc,2,0,0,0,0,0,,\n"
        ));
        assert!(
            m.contains("line 3") && m.contains("column x") && m.contains("abc"),
            "{m}"
        );
        let m = error(&format!(
            "{HEADER}0,0,1,2,0,0,0,0,0,,\n,0,1,2,0,0,0,0,0,,\n"
        ));
        assert!(m.contains("line 3") && m.contains("column t"), "{m}");
        let m = error(&format!("{HEADER}0,0,1,2,0\n"));
        assert!(
            m.contains("line 2") && m.contains("5 fields") && m.contains("11"),
            "{m}"
        );
        let m = error(&format!("{HEADER}0,-1,1,2,0,0,0,0,0,,\n"));
        assert!(m.contains("line 2") && m.contains("robot"), "{m}");
        let m = error(&format!("{HEADER}0,0,1,2,0,0,0,0,0,1,\n"));
        assert!(m.contains("line 2") && m.contains("ref_y"), "{m}");
        let m = error("t,robot,y\n");
        assert!(m.contains("line 1") && m.contains("`x`"), "{m}");
        assert!(error("").contains("empty"));
    }
}
