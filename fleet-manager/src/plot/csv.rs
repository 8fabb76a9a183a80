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

/// Positions of the wanted columns in a row.
#[derive(Debug, Clone, Copy)]
struct Columns {
    t: usize,
    robot: usize,
    x: usize,
    y: usize,
    reference: Option<(usize, usize)>,
    fields: usize,
}

pub struct Rows<R> {
    input: R,
    /// What the messages call the file.
    name: String,
    columns: Columns,
    line: u64,
    buf: Vec<u8>,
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
        let need = |col: &str| {
            find(col).ok_or_else(|| {
                BadInput(format!(
                    "{name} line 1: the header has no column `{col}` (header: {header})"
                ))
            })
        };
        let columns = Columns {
            t: need("t")?,
            robot: need("robot")?,
            x: need("x")?,
            y: need("y")?,
            reference: find("ref_x").zip(find("ref_y")),
            fields: names.len(),
        };
        Ok(Self {
            input,
            name: name.to_owned(),
            columns,
            line: 1,
            buf,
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

    fn parse(&self) -> Result<Row> {
        let c = &self.columns;
        let (rx, ry) = c.reference.unwrap_or((usize::MAX, usize::MAX));
        let wanted = [c.t, c.robot, c.x, c.y, rx, ry];
        let mut got: [&[u8]; 6] = [&[]; 6];
        let mut count = 0;
        for (i, field) in trim_eol(&self.buf).split(|b| *b == b',').enumerate() {
            for (w, g) in wanted.iter().zip(&mut got) {
                if *w == i {
                    *g = field;
                }
            }
            count = i + 1;
        }
        if count != c.fields {
            return Err(self.bad(format!("{count} fields where the header has {}", c.fields)));
        }
        let [t, robot, x, y, rx, ry] = got;
        let text = |field: &[u8]| String::from_utf8_lossy(field).trim().to_owned();
        let number = |field: &[u8], col: &str| -> Result<f64> {
            std::str::from_utf8(field)
                .ok()
                .and_then(|s| s.trim().parse::<f64>().ok())
                .ok_or_else(|| self.bad(format!("column {col}: `{}` is not a number", text(field))))
        };
        let robot = std::str::from_utf8(robot)
            .ok()
            .and_then(|s| s.trim().parse::<usize>().ok())
            .ok_or_else(|| {
                self.bad(format!("column robot: `{}` is not a robot id", text(robot)))
            })?;
        // Both empty: no reference at this tick.
        let reference = if c.reference.is_none() || (rx.is_empty() && ry.is_empty()) {
            None
        } else {
            Some([number(rx, "ref_x")?, number(ry, "ref_y")?])
                .filter(|r| r[0].is_finite() && r[1].is_finite())
        };
        Ok(Row {
            t: number(t, "t")?,
            robot,
            x: number(x, "x")?,
            y: number(y, "y")?,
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
