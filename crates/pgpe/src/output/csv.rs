//! `curves.csv` and `runs.csv`: writing, and reading both back, through the `csv` crate.
//!
//! The dialect is RFC 4180 with `\n` line ends: a field is quoted only when it contains a
//! comma, a quote or a line break, and quotes inside are doubled. Floats use Rust's `{}`
//! (shortest round-trip representation; `NaN`, `inf`, `-inf` for non-finite values), so
//! reading a file back gives bitwise-equal numbers. Reading accepts `\r\n` line ends and
//! skips blank lines.

use std::collections::HashMap;
use std::path::Path;

use super::write_atomic;
use crate::experiment::{Curve, ExperimentResult, RunResult};
use crate::history::{CurveKind, RunHistory};
use crate::{Error, Result};

/// Header line of `curves.csv`.
const CURVES_HEADER: [&str; 5] = ["arm", "episode", "mean", "std", "runs"];
/// Header line of `curves.csv` with evaluated curves.
const CURVES_HEADER_EVAL: [&str; 6] = ["arm", "curve", "episode", "mean", "std", "runs"];
/// Header line of `runs.csv`.
const RUNS_HEADER: [&str; 5] = ["arm", "run", "seed", "episode", "value"];
/// Header line of `runs.csv` with evaluated curves.
const RUNS_HEADER_EVAL: [&str; 6] = ["arm", "run", "seed", "curve", "episode", "value"];

/// The CSV text of `header` and `rows` (each row's fields already formatted).
fn csv_text<I>(header: &[&str], rows: I) -> String
where
    I: IntoIterator<Item = Vec<String>>,
{
    // Writing to memory cannot fail, and every field is UTF-8, so neither can the
    // conversion back to text.
    let mut w = ::csv::WriterBuilder::new()
        .quote_style(::csv::QuoteStyle::Necessary)
        .terminator(::csv::Terminator::Any(b'\n'))
        .from_writer(Vec::new());
    w.write_record(header).expect("writing CSV to memory");
    for row in rows {
        w.write_record(&row).expect("writing CSV to memory");
    }
    let bytes = w.into_inner().expect("writing CSV to memory");
    String::from_utf8(bytes).expect("CSV of UTF-8 fields is UTF-8")
}

/// The text of `curves.csv` for `curves`.
pub(crate) fn curves_text(curves: &[Curve]) -> String {
    curves_text_with(curves, &[])
}

/// The text of `curves.csv` for the sampled `curves` and the `evaluated` ones: without
/// evaluated curves the five columns `arm,episode,mean,std,runs`, with them a `curve`
/// column (`sampled` or `evaluated`) after `arm`, every sampled row first.
pub(crate) fn curves_text_with(curves: &[Curve], evaluated: &[Curve]) -> String {
    let with_kind = !evaluated.is_empty();
    let sets = [
        (CurveKind::Sampled, curves),
        (CurveKind::Evaluated, evaluated),
    ];
    let rows = sets.into_iter().flat_map(|(kind, set)| {
        set.iter().flat_map(move |c| {
            let points = c.episodes.iter().zip(&c.mean).zip(&c.std);
            points.map(move |((episode, mean), std)| {
                let mut row = vec![c.label.clone()];
                if with_kind {
                    row.push(kind.name().to_string());
                }
                row.extend([
                    episode.to_string(),
                    mean.to_string(),
                    std.to_string(),
                    c.runs.to_string(),
                ]);
                row
            })
        })
    });
    match with_kind {
        true => csv_text(&CURVES_HEADER_EVAL, rows),
        false => csv_text(&CURVES_HEADER, rows),
    }
}

/// The text of `runs.csv`: rows ordered by arm, run, then (when some run has an
/// evaluated curve, in a `curve` column after `seed`) the sampled curve before the
/// evaluated one, then episode.
pub(crate) fn runs_text(labels: &[String], runs: &[RunResult]) -> String {
    let with_kind = runs.iter().any(|r| !r.history.eval_grid.is_empty());
    let mut order: Vec<&RunResult> = runs.iter().collect();
    order.sort_by_key(|r| (r.arm, r.history.run));
    let rows = order.into_iter().flat_map(|r| {
        let label = labels
            .get(r.arm)
            .cloned()
            .unwrap_or_else(|| r.arm.to_string());
        let h = &r.history;
        [CurveKind::Sampled, CurveKind::Evaluated]
            .into_iter()
            .flat_map(move |kind| {
                let (grid, values) = h.curve(kind);
                let label = label.clone();
                grid.iter().zip(values).map(move |(episode, value)| {
                    let mut row = vec![label.clone(), h.run.to_string(), h.seed.to_string()];
                    if with_kind {
                        row.push(kind.name().to_string());
                    }
                    row.extend([episode.to_string(), value.to_string()]);
                    row
                })
            })
    });
    match with_kind {
        true => csv_text(&RUNS_HEADER_EVAL, rows),
        false => csv_text(&RUNS_HEADER, rows),
    }
}

/// Writes `curves.csv` (header `arm,episode,mean,std,runs`, one row per arm × grid
/// point) to `path`. An arm whose curve has no points has no rows.
pub fn write_curves_csv(path: &Path, curves: &[Curve]) -> Result<()> {
    write_atomic(path, curves_text(curves))
}

/// Writes `curves.csv` with the sampled `curves` and the `evaluated` ones: as
/// [`write_curves_csv`] when `evaluated` is empty, otherwise with the header
/// `arm,curve,episode,mean,std,runs` (`curve` is `sampled` or `evaluated`).
pub fn write_curves_csv_with(path: &Path, curves: &[Curve], evaluated: &[Curve]) -> Result<()> {
    write_atomic(path, curves_text_with(curves, evaluated))
}

/// Writes `runs.csv` (header `arm,run,seed,episode,value`, one row per arm × run × grid
/// point, ordered by arm, run, episode) to `path`; `labels[arm]` names each run's arm.
/// When some run has an evaluated curve the header is `arm,run,seed,curve,episode,value`
/// and each run's evaluated rows follow its sampled ones.
pub fn write_runs_csv(path: &Path, labels: &[String], runs: &[RunResult]) -> Result<()> {
    write_atomic(path, runs_text(labels, runs))
}

/// Reads a `curves.csv` back: one [`Curve`] per arm, in order of first appearance, with
/// the rows of each arm in file order (the sampled curves of a file that also has
/// evaluated ones). Malformed files give [`Error::Parse`] whose message starts with the
/// line number (`line 4: mean: invalid number "x"`).
pub fn read_curves(path: &Path) -> Result<Vec<Curve>> {
    read_curves_of(path, CurveKind::Sampled)
}

/// [`read_curves`] for the curves of `kind`: the evaluated ones are empty in a file
/// without them.
pub fn read_curves_of(path: &Path, kind: CurveKind) -> Result<Vec<Curve>> {
    let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
    let (sampled, evaluated) = parse_curve_sets(&text).map_err(|message| Error::Parse {
        path: path.to_path_buf(),
        message,
    })?;
    Ok(match kind {
        CurveKind::Sampled => sampled,
        CurveKind::Evaluated => evaluated,
    })
}

/// The records of a CSV text after its header line, which must be `plain` or
/// `with_kind`: whether it is the second, and each record as (line of the record's
/// start, fields).
fn records_after(
    text: &str,
    plain: &[&str],
    with_kind: &[&str],
) -> std::result::Result<(bool, impl Iterator<Item = RecordResult>), String> {
    let mut records = ::csv::ReaderBuilder::new()
        .has_headers(false)
        .flexible(true)
        .from_reader(text.as_bytes())
        .into_records()
        .map(record);
    let (_, found) = records
        .next()
        .transpose()?
        .ok_or_else(|| format!("line 1: empty file, expected header `{}`", plain.join(",")))?;
    if found != plain && found != with_kind {
        return Err(format!(
            "line 1: expected header `{}` (or `{}`), found {:?}",
            plain.join(","),
            with_kind.join(","),
            found.join(",")
        ));
    }
    Ok((found == with_kind, records))
}

/// One record: the line it starts on and its fields, or a one-line message.
type RecordResult = std::result::Result<(usize, Vec<String>), String>;

/// A record of the `csv` reader as (line of its start, fields); an error names the line.
fn record(r: std::result::Result<::csv::StringRecord, ::csv::Error>) -> RecordResult {
    let line = |p: Option<&::csv::Position>| p.map_or(0, |p| p.line() as usize);
    match r {
        Ok(r) => Ok((line(r.position()), r.iter().map(str::to_string).collect())),
        Err(e) => Err(format!("line {}: {e}", line(e.position()))),
    }
}

/// A record's fields without its `curve` column (at `at`, when the file has one) and the
/// kind that column names (sampled without one); `n` fields are expected in all.
fn split_kind(
    line: usize,
    mut fields: Vec<String>,
    at: Option<usize>,
    n: usize,
) -> std::result::Result<(CurveKind, Vec<String>), String> {
    if fields.len() != n {
        return Err(format!(
            "line {line}: expected {n} fields, found {}",
            fields.len()
        ));
    }
    let Some(at) = at else {
        return Ok((CurveKind::Sampled, fields));
    };
    let name = fields.remove(at);
    let kind = CurveKind::from_name(&name).ok_or_else(|| {
        format!("line {line}: curve: expected \"sampled\" or \"evaluated\", found {name:?}")
    })?;
    Ok((kind, fields))
}

/// Parses the text of a `curves.csv`; the error is a one-line message with the line
/// number.
#[cfg(test)]
pub(crate) fn parse_curves(text: &str) -> std::result::Result<Vec<Curve>, String> {
    Ok(parse_curve_sets(text)?.0)
}

/// Parses the text of a `curves.csv` into its sampled and its evaluated curves (empty
/// without a `curve` column); the error is a one-line message with the line number.
pub(crate) fn parse_curve_sets(
    text: &str,
) -> std::result::Result<(Vec<Curve>, Vec<Curve>), String> {
    let (with_kind, records) = records_after(text, &CURVES_HEADER, &CURVES_HEADER_EVAL)?;
    let (at, n) = if with_kind { (Some(1), 6) } else { (None, 5) };
    let (mut sampled, mut evaluated) = (Vec::new(), Vec::new());
    let mut index: HashMap<(CurveKind, String), usize> = HashMap::new();
    for record in records {
        let (line, fields) = record?;
        let (kind, fields) = split_kind(line, fields, at, n)?;
        let [label, episode, mean, std, runs]: [String; 5] = fields
            .try_into()
            .map_err(|_| format!("line {line}: expected {n} fields"))?;
        let episode: u64 = parse_field(line, "episode", &episode)?;
        let mean: f64 = parse_field(line, "mean", &mean)?;
        let std: f64 = parse_field(line, "std", &std)?;
        let runs: usize = parse_field(line, "runs", &runs)?;
        let curves: &mut Vec<Curve> = match kind {
            CurveKind::Sampled => &mut sampled,
            CurveKind::Evaluated => &mut evaluated,
        };
        let i = match index.get(&(kind, label.clone())) {
            Some(&i) => i,
            None => {
                index.insert((kind, label.clone()), curves.len());
                curves.push(Curve {
                    label,
                    episodes: Vec::new(),
                    mean: Vec::new(),
                    std: Vec::new(),
                    runs,
                });
                curves.len() - 1
            }
        };
        let c = &mut curves[i];
        if c.runs != runs {
            return Err(format!(
                "line {line}: arm {:?} has runs {runs} here but {} earlier",
                c.label, c.runs
            ));
        }
        if let Some(&last) = c.episodes.last()
            && episode <= last
        {
            return Err(format!(
                "line {line}: arm {:?}: episode {episode} does not come after {last}",
                c.label
            ));
        }
        c.episodes.push(episode);
        c.mean.push(mean);
        c.std.push(std);
    }
    Ok((sampled, evaluated))
}

/// Reads a `runs.csv` back as the experiment it holds: arms in order of first
/// appearance, each run's curves bit for bit (the evaluated ones too, when the file has
/// them). The file keeps only the curves, so each run's `best_return` is NaN, its
/// `episodes` the last grid point and its `final_center` empty. Malformed files give
/// [`Error::Parse`] whose message starts with the line number.
pub fn read_runs(path: &Path) -> Result<ExperimentResult> {
    let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
    parse_runs(&text).map_err(|message| Error::Parse {
        path: path.to_path_buf(),
        message,
    })
}

/// Parses the text of a `runs.csv`; the error is a one-line message with the line number.
fn parse_runs(text: &str) -> std::result::Result<ExperimentResult, String> {
    let mut labels: Vec<String> = Vec::new();
    let mut runs: Vec<RunResult> = Vec::new();
    let mut index: HashMap<(usize, usize), usize> = HashMap::new();
    // the line of each run's last row, for errors found after the loop
    let mut lines: HashMap<(usize, usize), usize> = HashMap::new();
    let (with_kind, records) = records_after(text, &RUNS_HEADER, &RUNS_HEADER_EVAL)?;
    let (at, n) = if with_kind { (Some(3), 6) } else { (None, 5) };
    for record in records {
        let (line, fields) = record?;
        let (kind, fields) = split_kind(line, fields, at, n)?;
        let [label, run, seed, episode, value]: [String; 5] = fields
            .try_into()
            .map_err(|_| format!("line {line}: expected {n} fields"))?;
        let run: usize = parse_field(line, "run", &run)?;
        let seed: u64 = parse_field(line, "seed", &seed)?;
        let episode: u64 = parse_field(line, "episode", &episode)?;
        let value: f64 = parse_field(line, "value", &value)?;
        let arm = match labels.iter().position(|l| *l == label) {
            Some(arm) => arm,
            None => {
                labels.push(label);
                labels.len() - 1
            }
        };
        let i = *index.entry((arm, run)).or_insert_with(|| {
            runs.push(RunResult {
                arm,
                history: RunHistory {
                    run,
                    seed,
                    grid: Vec::new(),
                    values: Vec::new(),
                    best_return: f64::NAN,
                    episodes: 0,
                    final_center: Vec::new(),
                    eval_grid: Vec::new(),
                    eval_values: Vec::new(),
                },
            });
            runs.len() - 1
        });
        let h = &mut runs[i].history;
        if h.seed != seed {
            return Err(format!(
                "line {line}: run {run} of {:?} has seed {seed} here but {} earlier",
                labels[arm], h.seed
            ));
        }
        let (grid, values) = match kind {
            CurveKind::Sampled => (&mut h.grid, &mut h.values),
            CurveKind::Evaluated => (&mut h.eval_grid, &mut h.eval_values),
        };
        if let Some(&last) = grid.last()
            && episode <= last
        {
            return Err(format!(
                "line {line}: run {run} of {:?}: episode {episode} does not come after {last}",
                labels[arm]
            ));
        }
        grid.push(episode);
        values.push(value);
        if kind == CurveKind::Sampled {
            h.episodes = episode;
        }
        lines.insert((arm, run), line);
    }
    runs.sort_by_key(|r| (r.arm, r.history.run));
    // an arm's curve is taken over its runs point by point: they must share one grid
    for pair in runs.windows(2) {
        let (a, b) = (&pair[0], &pair[1]);
        for kind in [CurveKind::Sampled, CurveKind::Evaluated] {
            let (ga, gb) = (a.history.curve(kind).0, b.history.curve(kind).0);
            if a.arm == b.arm && ga != gb {
                let what = match kind {
                    CurveKind::Sampled => "episodes",
                    CurveKind::Evaluated => "evaluated episodes",
                };
                return Err(format!(
                    "line {}: run {} of {:?} has other {what} than run {} ({} points, not {})",
                    lines[&(b.arm, b.history.run)],
                    b.history.run,
                    labels[b.arm],
                    a.history.run,
                    gb.len(),
                    ga.len()
                ));
            }
        }
    }
    Ok(ExperimentResult::from_runs(labels, runs))
}

/// Parses one field, naming the line and the column on failure.
fn parse_field<T: std::str::FromStr>(
    line: usize,
    column: &str,
    text: &str,
) -> std::result::Result<T, String> {
    text.parse().map_err(|_| {
        let kind = if ["episode", "runs", "run", "seed"].contains(&column) {
            "integer"
        } else {
            "number"
        };
        format!("line {line}: {column}: invalid {kind} {text:?}")
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn curve(label: &str, mean: Vec<f64>, std: Vec<f64>) -> Curve {
        Curve {
            label: label.into(),
            episodes: (1..=mean.len() as u64).map(|k| 20 * k).collect(),
            mean,
            std,
            runs: 3,
        }
    }

    /// The label field of a curves.csv row as written.
    fn written_label(label: &str) -> String {
        let text = curves_text(&[curve(label, vec![1.0], vec![0.0])]);
        let row = text.strip_prefix("arm,episode,mean,std,runs\n").unwrap();
        row.strip_suffix(",20,1,0,3\n").unwrap().to_string()
    }

    #[test]
    fn quoting_only_when_needed() {
        assert_eq!(written_label("PGPE (SyS)"), "PGPE (SyS)");
        assert_eq!(written_label(" spaced "), " spaced ");
        assert_eq!(written_label(""), "");
        assert_eq!(written_label("a,b"), "\"a,b\"");
        assert_eq!(written_label("say \"hi\""), "\"say \"\"hi\"\"\"");
        assert_eq!(written_label("two\nlines"), "\"two\nlines\"");
        assert_eq!(written_label("cr\r"), "\"cr\r\"");
        assert_eq!(written_label("#hash; tab\t"), "#hash; tab\t");
    }

    #[test]
    fn header_and_rows() {
        let text = curves_text(&[curve("x,y", vec![1.5, -0.25], vec![0.0, 2.0])]);
        assert_eq!(
            text,
            "arm,episode,mean,std,runs\n\"x,y\",20,1.5,0,3\n\"x,y\",40,-0.25,2,3\n"
        );
    }

    #[test]
    fn round_trip_is_bitwise() {
        let tricky = vec![
            0.1 + 0.2,
            -1.0 / 3.0,
            1e-300,
            f64::MAX,
            -0.0,
            5e-324,
            f64::INFINITY,
            f64::NEG_INFINITY,
            123_456_789.123_456_79,
        ];
        let std: Vec<f64> = tricky.iter().map(|x| x.abs() * 0.7).collect();
        let curves = vec![
            curve("PGPE (SyS)", tricky.clone(), std.clone()),
            curve("with \"quotes\", commas\nand lines", std, tricky),
            curve("lonely", vec![f64::NAN], vec![f64::NAN]),
        ];
        let back = parse_curves(&curves_text(&curves)).unwrap();
        assert_eq!(back.len(), curves.len());
        for (a, b) in curves.iter().zip(&back) {
            assert_eq!(a.label, b.label);
            assert_eq!(a.episodes, b.episodes);
            assert_eq!(a.runs, b.runs);
            let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
            if a.label == "lonely" {
                assert!(b.mean[0].is_nan() && b.std[0].is_nan());
            } else {
                assert_eq!(bits(&a.mean), bits(&b.mean));
                assert_eq!(bits(&a.std), bits(&b.std));
            }
        }
    }

    #[test]
    fn file_round_trip_and_crlf() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("curves.csv");
        let curves = vec![
            curve("a", vec![1.0, 2.0], vec![0.5, 0.25]),
            curve("b", vec![3.0], vec![0.0]),
        ];
        write_curves_csv(&path, &curves).unwrap();
        assert_eq!(read_curves(&path).unwrap(), curves);
        let crlf = std::fs::read_to_string(&path)
            .unwrap()
            .replace('\n', "\r\n");
        assert_eq!(parse_curves(&crlf).unwrap(), curves);
    }

    #[test]
    fn rows_group_by_first_appearance() {
        let text = "arm,episode,mean,std,runs\nb,10,1,0,2\na,10,2,0,2\nb,20,3,0,2\n\n";
        let curves = parse_curves(text).unwrap();
        assert_eq!(curves.len(), 2);
        assert_eq!(curves[0].label, "b");
        assert_eq!(curves[0].episodes, vec![10, 20]);
        assert_eq!(curves[0].mean, vec![1.0, 3.0]);
        assert_eq!(curves[1].label, "a");
        assert_eq!(parse_curves("arm,episode,mean,std,runs\n").unwrap(), vec![]);
    }

    #[test]
    fn malformed_files_name_the_line() {
        let h = "arm,episode,mean,std,runs\n";
        let cases = [
            ("", "line 1: empty file"),
            ("arm,mean\n", "line 1: expected header"),
            (
                &format!("{h}a,10,1,0,2\na,20,1,0\n") as &str,
                "line 3: expected 5 fields, found 4",
            ),
            (
                &format!("{h}a,ten,1,0,2\n"),
                "line 2: episode: invalid integer \"ten\"",
            ),
            (
                &format!("{h}a,10,x,0,2\n"),
                "line 2: mean: invalid number \"x\"",
            ),
            (
                &format!("{h}a,10,1,0,-2\n"),
                "line 2: runs: invalid integer \"-2\"",
            ),
            (
                &format!("{h}\"a\nb\",10,1,0,2\nc,10,1,y,2\n"),
                "line 4: std",
            ),
            (
                // a quote never closed takes the rest of the file into one field
                &format!("{h}\"open,10,1,0,2\na,20,1,0,2\n"),
                "line 2: expected 5 fields, found 1",
            ),
            (
                &format!("{h}a,10,1,0,2\na,10,1,0,2\n"),
                "line 3: arm \"a\": episode 10 does not come after 10",
            ),
            (
                &format!("{h}a,10,1,0,2\na,20,1,0,3\n"),
                "line 3: arm \"a\" has runs 3 here but 2 earlier",
            ),
        ];
        for (text, want) in cases {
            let err = parse_curves(text).unwrap_err();
            assert!(
                err.starts_with(want),
                "{text:?}: got {err:?}, want {want:?}"
            );
            assert!(!err.contains('\n'), "multi-line message {err:?}");
        }
    }

    #[test]
    fn stray_quotes_are_read_as_text() {
        // as most CSV readers do: text after a closing quote and a quote inside an
        // unquoted field are kept
        let h = "arm,episode,mean,std,runs\n";
        let curves = parse_curves(&format!("{h}\"a\"x,10,1,0,2\na\"b,10,1,0,2\n")).unwrap();
        let labels: Vec<&str> = curves.iter().map(|c| c.label.as_str()).collect();
        assert_eq!(labels, ["ax", "a\"b"]);
    }

    #[test]
    fn read_errors_are_typed() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("curves.csv");
        std::fs::write(&path, "arm,episode,mean,std,runs\na,1,2\n").unwrap();
        match read_curves(&path).unwrap_err() {
            Error::Parse { path: p, message } => {
                assert_eq!(p, path);
                assert!(message.starts_with("line 2:"), "{message}");
            }
            other => panic!("expected Error::Parse, got {other:?}"),
        }
        let missing = dir.path().join("missing.csv");
        match read_curves(&missing).unwrap_err() {
            Error::Io { path: p, .. } => assert_eq!(p, missing),
            other => panic!("expected Error::Io, got {other:?}"),
        }
    }

    #[test]
    fn runs_rows_are_ordered() {
        let run = |arm, run, seed| RunResult {
            arm,
            history: RunHistory {
                run,
                seed,
                grid: vec![10, 20],
                values: vec![-1.5, f64::NAN],
                best_return: 0.0,
                episodes: 20,
                final_center: vec![],
                eval_grid: vec![],
                eval_values: vec![],
            },
        };
        let labels = vec!["p,q".to_string(), "r".to_string()];
        let text = runs_text(&labels, &[run(1, 0, 5), run(0, 1, 4), run(0, 0, 3)]);
        assert_eq!(
            text,
            "arm,run,seed,episode,value\n\
             \"p,q\",0,3,10,-1.5\n\"p,q\",0,3,20,NaN\n\
             \"p,q\",1,4,10,-1.5\n\"p,q\",1,4,20,NaN\n\
             r,0,5,10,-1.5\nr,0,5,20,NaN\n"
        );
    }

    #[test]
    fn runs_read_back_bit_for_bit() {
        let run = |arm, run, values: Vec<f64>| RunResult {
            arm,
            history: RunHistory {
                run,
                seed: 1000 + run as u64,
                grid: (1..=values.len() as u64).map(|k| 10 * k).collect(),
                episodes: 10 * values.len() as u64,
                values,
                best_return: f64::NAN,
                final_center: vec![],
                eval_grid: vec![],
                eval_values: vec![],
            },
        };
        let labels = vec!["with \"quotes\", commas".to_string(), "b".to_string()];
        let runs = vec![
            run(0, 0, vec![0.1 + 0.2, -1.0 / 3.0]),
            run(0, 2, vec![5e-324, f64::INFINITY]),
            run(1, 0, vec![f64::MAX, -0.0]),
            run(1, 2, vec![1e-300, 7.0]),
        ];
        let back = parse_runs(&runs_text(&labels, &runs)).unwrap();
        assert_eq!(back.labels, labels);
        assert_eq!(back.runs.len(), runs.len());
        for (a, b) in runs.iter().zip(&back.runs) {
            let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
            assert_eq!(
                (a.arm, a.history.run, a.history.seed),
                (b.arm, b.history.run, b.history.seed)
            );
            assert_eq!(
                (&a.history.grid, a.history.episodes),
                (&b.history.grid, b.history.episodes)
            );
            assert_eq!(bits(&a.history.values), bits(&b.history.values));
            assert!(b.history.best_return.is_nan() && b.history.final_center.is_empty());
        }
        assert_eq!(back.curves[1].runs, 2);
        assert_eq!(back.curves[1].mean[1], 3.5);
        // rows of one run need not be contiguous, runs come back in (arm, run) order
        let text = "arm,run,seed,episode,value\nb,1,7,10,1\na,0,6,10,2\nb,1,7,20,3\n";
        let back = parse_runs(text).unwrap();
        assert_eq!(back.labels, ["b", "a"]);
        assert_eq!(back.runs[0].history.values, [1.0, 3.0]);
    }

    #[test]
    fn malformed_runs_name_the_line() {
        let h = "arm,run,seed,episode,value\n";
        let cases = [
            (
                "arm,episode,mean,std,runs\n",
                "line 1: expected header `arm,run,seed",
            ),
            (
                &format!("{h}a,0,1,10\n") as &str,
                "line 2: expected 5 fields, found 4",
            ),
            (
                &format!("{h}a,-1,1,10,0\n"),
                "line 2: run: invalid integer \"-1\"",
            ),
            (
                &format!("{h}a,0,x,10,0\n"),
                "line 2: seed: invalid integer \"x\"",
            ),
            (
                &format!("{h}a,0,1,10,v\n"),
                "line 2: value: invalid number \"v\"",
            ),
            (
                &format!("{h}a,0,1,10,0\na,0,2,20,0\n"),
                "line 3: run 0 of \"a\" has seed 2 here but 1 earlier",
            ),
            (
                &format!("{h}a,0,1,20,0\na,0,1,10,0\n"),
                "line 3: run 0 of \"a\": episode 10 does not come after 20",
            ),
            (
                &format!("{h}a,0,1,10,0\na,0,1,20,0\na,1,2,10,0\n"),
                "line 4: run 1 of \"a\" has other episodes than run 0 (1 points, not 2)",
            ),
            (
                &format!("{h}a,0,1,10,0\na,1,2,10,0\na,1,2,20,0\nb,0,1,10,0\n"),
                "line 4: run 1 of \"a\" has other episodes than run 0 (2 points, not 1)",
            ),
        ];
        for (text, want) in cases {
            let err = parse_runs(text).unwrap_err();
            assert!(
                err.starts_with(want),
                "{text:?}: got {err:?}, want {want:?}"
            );
        }
    }

    #[test]
    fn evaluated_curves_add_a_curve_column_and_read_back() {
        let sampled = vec![curve("a", vec![1.0, 2.0], vec![0.5, 0.25])];
        let evaluated = vec![Curve {
            episodes: vec![0, 20, 40],
            ..curve(
                "a",
                vec![-1.0, 0.1 + 0.2, 3.0],
                vec![0.0, 1.0, f64::INFINITY],
            )
        }];
        let text = curves_text_with(&sampled, &evaluated);
        assert_eq!(
            text,
            "arm,curve,episode,mean,std,runs\n\
             a,sampled,20,1,0.5,3\na,sampled,40,2,0.25,3\n\
             a,evaluated,0,-1,0,3\na,evaluated,20,0.30000000000000004,1,3\n\
             a,evaluated,40,3,inf,3\n"
        );
        assert_eq!(
            parse_curve_sets(&text).unwrap(),
            (sampled.clone(), evaluated)
        );
        // without evaluated curves: the old five columns, byte for byte
        assert_eq!(curves_text_with(&sampled, &[]), curves_text(&sampled));
        let bad = "arm,curve,episode,mean,std,runs\na,other,20,1,0,3\n";
        let err = parse_curve_sets(bad).unwrap_err();
        assert!(err.starts_with("line 2: curve: expected"), "{err}");
        let short = "arm,curve,episode,mean,std,runs\na,sampled,20,1,0\n";
        let err = parse_curve_sets(short).unwrap_err();
        assert!(
            err.starts_with("line 2: expected 6 fields, found 5"),
            "{err}"
        );
    }

    #[test]
    fn runs_with_evaluated_curves_read_back_bit_for_bit() {
        let run = |arm, run, last: f64| RunResult {
            arm,
            history: RunHistory {
                run,
                seed: 10 + run as u64,
                grid: vec![10, 20],
                values: vec![-1.5, last],
                best_return: f64::NAN,
                episodes: 20,
                final_center: vec![],
                eval_grid: vec![0, 20],
                eval_values: vec![-2.0, 1.0 / 3.0 + last],
            },
        };
        let labels = vec!["a".to_string(), "b".to_string()];
        let runs = vec![run(0, 0, 1.0), run(0, 1, 2.0), run(1, 0, 5.0)];
        let text = runs_text(&labels, &runs);
        assert!(text.starts_with(
            "arm,run,seed,curve,episode,value\n\
             a,0,10,sampled,10,-1.5\na,0,10,sampled,20,1\n\
             a,0,10,evaluated,0,-2\na,0,10,evaluated,20,1.3333333333333333\n\
             a,1,11,sampled,10,-1.5\n"
        ));
        let back = parse_runs(&text).unwrap();
        let text_of = |r: &[RunResult]| serde_json::to_string(r).unwrap();
        assert_eq!(text_of(&back.runs), text_of(&runs));
        assert_eq!(back.evaluated.len(), 2);
        assert_eq!(
            back.evaluated[0].mean[1],
            (runs[0].history.eval_values[1] + runs[1].history.eval_values[1]) / 2.0
        );
        // an arm's runs must share the evaluated grid too
        let mut odd = runs.clone();
        odd[1].history.eval_grid = vec![0, 30];
        let err = parse_runs(&runs_text(&labels, &odd)).unwrap_err();
        assert!(err.contains("other evaluated episodes"), "{err}");
    }
}
