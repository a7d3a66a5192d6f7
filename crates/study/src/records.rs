//! The record sheets of a day with real robots, and their import (docs/model.md §7.16): E0
//! trials timed by hand, and prey counted in the arena during a run. Each sheet is a CSV
//! template to fill in (on a laptop, or from the printed page) and a printable page of the
//! same table; [`import_e0`] turns a filled E0 sheet into the trials file `calibrate` and
//! `analyse --e0` read, [`import_counts`] a filled count sheet into the `timeseries.csv` of a
//! run directory, whose `prey_in_arena` column `analyse` reads.

use crate::sheets::clock;
use std::fmt;

/// A filled sheet that cannot be read: the file, the line (from 1, the header is line 1)
/// and what is wrong.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct SheetError {
    /// The sheet's file.
    pub file: String,
    /// The line, if one is at fault.
    pub line: Option<usize>,
    /// What is wrong, and what is allowed.
    pub message: String,
}

impl fmt::Display for SheetError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self.line {
            Some(l) => write!(f, "{}, line {l}: {}", self.file, self.message),
            None => write!(f, "{}: {}", self.file, self.message),
        }
    }
}

impl std::error::Error for SheetError {}

/// The columns of the E0 sheet.
pub const E0_COLUMNS: [&str; 5] = ["trial", "robot", "time", "found", "note"];
/// The columns of the prey-count sheet.
pub const COUNT_COLUMNS: [&str; 4] = ["time_s", "clock", "prey_in_arena", "note"];

fn csv_line(cells: &[&str]) -> String {
    let quote = |c: &&str| {
        if c.contains([',', '"', '\n']) { format!("\"{}\"", c.replace('"', "\"\"")) } else { c.to_string() }
    };
    cells.iter().map(quote).collect::<Vec<_>>().join(",") + "\n"
}

/// The E0 sheet's CSV template: `trials` numbered rows to fill with the robot, the time
/// to find (seconds, or mm:ss), whether it found the prey (yes/no: no if the trial was
/// stopped first, with the time it was stopped) and a note.
pub fn e0_csv(trials: u32) -> String {
    let mut s = csv_line(&E0_COLUMNS);
    for t in 1..=trials {
        s.push_str(&csv_line(&[&t.to_string(), "", "", "", ""]));
    }
    s
}

/// The prey-count sheet's CSV template for a run of `duration_s`: a row every `every_s`
/// seconds from 0, with its clock, for the number of prey lying in the arena then.
pub fn counts_csv(duration_s: u32, every_s: u32) -> String {
    let mut s = csv_line(&COUNT_COLUMNS);
    for t in (0..=duration_s).step_by(every_s.max(1) as usize) {
        s.push_str(&csv_line(&[&t.to_string(), &clock(t), "", ""]));
    }
    s
}

/// A printable page of a sheet: a title, the instructions, and the table with its rows
/// empty where they are to be filled.
fn page(title: &str, instructions: &str, header: &[&str], rows: &[Vec<String>]) -> String {
    let head: String = header.iter().map(|h| format!("<th>{h}</th>")).collect();
    let body: String = rows
        .iter()
        .map(|r| format!("<tr>{}</tr>\n", r.iter().map(|c| format!("<td>{c}</td>")).collect::<String>()))
        .collect();
    format!(
        r#"<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8"><title>{title}</title>
<style>
body {{ font-family: sans-serif; margin: 2em; color: #111; }}
table {{ border-collapse: collapse; }}
th, td {{ border: 1px solid #888; padding: 0.35em 0.8em; min-width: 4em; height: 1.4em; text-align: right; }}
td:last-child {{ min-width: 16em; }}
@media print {{
  body {{ margin: 0; font-size: 10pt; }}
  tr {{ page-break-inside: avoid; break-inside: avoid; }}
  thead {{ display: table-header-group; }}
}}
</style></head><body>
<h1>{title}</h1>
<p>{instructions}</p>
<table>
<thead><tr>{head}</tr></thead>
<tbody>
{body}</tbody></table>
</body></html>
"#
    )
}

/// The E0 sheet's printable page.
pub fn e0_html(trials: u32) -> String {
    let rows: Vec<Vec<String>> =
        (1..=trials).map(|t| vec![t.to_string(), String::new(), String::new(), String::new(), String::new()]).collect();
    page(
        "E0: time to find a prey, timed by hand",
        "One robot alone in the arena, searching with no timeout, one prey placed as the protocol says. Start the clock when the robot leaves the nest; stop it when its gripper closes on the prey. Write the robot's number, the time (seconds, or mm:ss), and found = yes; if you stop a trial before it finds the prey, write the time you stopped and found = no. Then type the rows into e0.csv and run <code>preyswarm import e0 e0.csv</code>.",
        &["trial", "robot", "time", "found", "note"],
        &rows,
    )
}

/// The prey-count sheet's printable page for a run of `duration_s`, a row every `every_s`.
pub fn counts_html(duration_s: u32, every_s: u32, source: &str) -> String {
    let rows: Vec<Vec<String>> = (0..=duration_s)
        .step_by(every_s.max(1) as usize)
        .map(|t| vec![t.to_string(), clock(t), String::new(), String::new()])
        .collect();
    page(
        &format!("Prey in the arena: {source}"),
        "At each time, count the prey lying in the arena outside the nest (not those a robot is pulling into the nest, nor those already in it). Then type the counts into counts.csv and run <code>preyswarm import counts counts.csv --run DIR</code> with the run directory the base station wrote.",
        &["time, s", "clock", "prey in the arena", "note"],
        &rows,
    )
}

/// A time as the sheets take it: seconds (`175`, `175.5`) or a clock (`02:55`, `2:55.5`,
/// `1:02:55`).
pub fn parse_time(s: &str) -> Option<f64> {
    let s = s.trim();
    let v = if s.contains(':') {
        let parts: Vec<&str> = s.split(':').collect();
        if parts.len() > 3 {
            return None;
        }
        let mut v = 0.0;
        for (i, p) in parts.iter().enumerate() {
            let x: f64 = p.trim().parse().ok()?;
            // Minutes and seconds below 60; only the first field may be larger.
            if x.is_nan() || x < 0.0 || (i > 0 && x >= 60.0) || (i + 1 < parts.len() && x.fract() != 0.0) {
                return None;
            }
            v = v * 60.0 + x;
        }
        v
    } else {
        s.parse().ok()?
    };
    (v.is_finite() && v >= 0.0).then_some(v)
}

/// The rows of a sheet that are filled in: each with its line number and cells.
type Filled = Vec<(usize, Vec<String>)>;

/// Reads a filled sheet: where its `need`ed columns are (they may be in any order, with
/// more beside them), and the rows whose `key` cell is filled, with their line numbers.
fn rows(text: &str, file: &str, need: &[&str], key: &str) -> Result<(Vec<usize>, Filled), SheetError> {
    let err = |line: Option<usize>, message: String| SheetError { file: file.to_string(), line, message };
    let mut r = csv::ReaderBuilder::new().flexible(true).trim(csv::Trim::All).from_reader(text.as_bytes());
    let header: Vec<String> =
        r.headers().map_err(|e| err(Some(1), e.to_string()))?.iter().map(str::to_string).collect();
    let cols = need
        .iter()
        .map(|n| {
            header
                .iter()
                .position(|h| h == n)
                .ok_or_else(|| err(Some(1), format!("no `{n}` column (the sheet's columns: {})", need.join(", "))))
        })
        .collect::<Result<Vec<_>, _>>()?;
    let k = header.iter().position(|h| h == key).expect("key is needed");
    let mut out = Vec::new();
    for rec in r.records() {
        let rec = rec.map_err(|e| err(e.position().map(|p| p.line() as usize), e.to_string()))?;
        let line = rec.position().map_or(0, |p| p.line() as usize);
        if rec.get(k).is_none_or(str::is_empty) {
            continue;
        }
        out.push((line, (0..header.len()).map(|i| rec.get(i).unwrap_or("").to_string()).collect()));
    }
    Ok((cols, out))
}

/// A filled E0 sheet as the trials file `calibrate` and `analyse --e0` read
/// (`time_s,found,robot`). Rows without a time are trials not run and are left out.
pub fn import_e0(text: &str, file: &str) -> Result<String, SheetError> {
    let (cols, filled) = rows(text, file, &["trial", "robot", "time", "found"], "time")?;
    let err = |line: usize, message: String| SheetError { file: file.to_string(), line: Some(line), message };
    let mut out = csv_line(&["time_s", "found", "robot"]);
    for (line, cells) in &filled {
        let time = parse_time(&cells[cols[2]]).ok_or_else(|| {
            err(*line, format!("time `{}` is not a time: give seconds (175) or mm:ss (02:55)", cells[cols[2]]))
        })?;
        let found = match cells[cols[3]].to_ascii_lowercase().as_str() {
            "yes" | "y" | "true" | "1" => "true",
            "no" | "n" | "false" | "0" => "false",
            other => return Err(err(*line, format!("found `{other}` must be yes or no"))),
        };
        let robot = &cells[cols[1]];
        if !robot.is_empty() && robot.trim_start_matches("Mind").parse::<u32>().is_err() {
            return Err(err(*line, format!("robot `{robot}` is not a robot's number (3, or Mind3)")));
        }
        let robot = if robot.is_empty() { String::new() } else { format!("Mind{}", robot.trim_start_matches("Mind")) };
        out.push_str(&csv_line(&[&time.to_string(), found, &robot]));
    }
    if filled.is_empty() {
        return Err(SheetError {
            file: file.to_string(),
            line: None,
            message: "no trial has a time: nothing to import".into(),
        });
    }
    Ok(out)
}

/// A filled prey-count sheet as a run directory's `timeseries.csv` for a run of
/// `duration_s`: one row a second (`time_s,prey_in_arena`), each count holding until the
/// next. The first count must be at 0 s and the times must rise.
pub fn import_counts(text: &str, file: &str, duration_s: f64) -> Result<String, SheetError> {
    let (cols, filled) = rows(text, file, &["time_s", "prey_in_arena"], "prey_in_arena")?;
    let err = |line: usize, message: String| SheetError { file: file.to_string(), line: Some(line), message };
    let mut counts: Vec<(u32, u32)> = Vec::new();
    for (line, cells) in &filled {
        let t = parse_time(&cells[cols[0]]).filter(|t| t.fract() == 0.0 && *t <= duration_s).ok_or_else(|| {
            err(*line, format!("time `{}` must be a whole second from 0 to the run's {duration_s} s", cells[cols[0]]))
        })? as u32;
        let n: u32 = cells[cols[1]]
            .parse()
            .map_err(|_| err(*line, format!("prey_in_arena `{}` is not a count", cells[cols[1]])))?;
        if counts.last().is_some_and(|&(p, _)| t <= p) {
            return Err(err(*line, format!("time {t} s does not come after the row before")));
        }
        if counts.is_empty() && t != 0 {
            return Err(err(
                *line,
                "the first count must be at 0 s (write 0 if the arena is empty at the start)".into(),
            ));
        }
        counts.push((t, n));
    }
    if counts.is_empty() {
        return Err(SheetError {
            file: file.to_string(),
            line: None,
            message: "no count is filled in: nothing to import".into(),
        });
    }
    let mut out = csv_line(&["time_s", "prey_in_arena"]);
    let mut k = 0;
    for s in 0..=duration_s.floor() as u32 {
        while k + 1 < counts.len() && counts[k + 1].0 <= s {
            k += 1;
        }
        out.push_str(&format!("{s},{}\n", counts[k].1));
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn times_read_as_seconds_or_clocks() {
        assert_eq!(parse_time("175"), Some(175.0));
        assert_eq!(parse_time(" 02:55 "), Some(175.0));
        assert_eq!(parse_time("2:55.5"), Some(175.5));
        assert_eq!(parse_time("1:02:55"), Some(3775.0));
        assert_eq!(parse_time("75:00"), Some(4500.0));
        for bad in ["", "2:75", "1.5:00", "-3", "x", "1:2:3:4", "inf"] {
            assert_eq!(parse_time(bad), None, "{bad}");
        }
    }

    #[test]
    fn a_filled_e0_sheet_imports_its_run_trials_and_names_a_bad_line() {
        let mut sheet = e0_csv(4);
        assert_eq!(sheet.lines().count(), 5);
        sheet = sheet.replace("1,,,,\n", "1,3,06:56,yes,\n").replace("2,,,,\n", "2,Mind4,1200,no,stopped\n");
        let out = import_e0(&sheet, "e0.csv").unwrap();
        assert_eq!(out, "time_s,found,robot\n416,true,Mind3\n1200,false,Mind4\n");
        let bad = sheet.replace("1200,no", "1200,maybe");
        assert_eq!(
            import_e0(&bad, "e0.csv").unwrap_err().to_string(),
            "e0.csv, line 3: found `maybe` must be yes or no"
        );
        assert!(import_e0(&e0_csv(3), "e0.csv").unwrap_err().to_string().contains("nothing to import"));
    }

    #[test]
    fn counts_hold_until_the_next_and_must_start_at_zero_and_rise() {
        let sheet = counts_csv(180, 60);
        assert_eq!(sheet.lines().nth(2), Some("60,01:00,,"));
        let filled = sheet
            .replace("0,00:00,,", "0,00:00,0,")
            .replace("60,01:00,,", "60,01:00,2,")
            .replace("180,03:00,,", "180,03:00,1,");
        let ts = import_counts(&filled, "c.csv", 180.0).unwrap();
        let v: Vec<&str> = ts.lines().collect();
        assert_eq!(v.len(), 182);
        assert_eq!((v[1], v[60], v[61], v[180], v[181]), ("0,0", "59,0", "60,2", "179,2", "180,1"));
        let late = sheet.replace("60,01:00,,", "60,01:00,2,");
        assert!(
            import_counts(&late, "c.csv", 180.0)
                .unwrap_err()
                .to_string()
                .contains("line 3: the first count must be at 0 s")
        );
        let back = filled.replace("180,03:00,1,", "30,03:00,1,");
        assert!(import_counts(&back, "c.csv", 180.0).unwrap_err().to_string().contains("does not come after"));
        let beyond = filled.replace("180,03:00,1,", "181,03:01,1,");
        assert!(import_counts(&beyond, "c.csv", 180.0).is_err());
    }
}
