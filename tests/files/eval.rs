//! `groundtrack eval --quick`: every experiment of the paper run shortened, the report's
//! tables read back (each row as many cells as its header, every figure of ours a number),
//! every figure a PNG of the size the report draws. The carpet test in it is the one that
//! shows the four-quadrant rule at work (rule on: searches over the tile rejected, the
//! vehicle stays on the path; rule off: matches on the carpet accepted, it leaves the path).
//! Run in release.

#![allow(clippy::unwrap_used)] // tests may unwrap

use std::collections::BTreeMap;

use crate::common::{groundtrack, temp_dir};

/// The report's tables by their section's title: header and rows of cells.
fn tables(md: &str) -> BTreeMap<String, (Vec<String>, Vec<Vec<String>>)> {
    let cells = |line: &str| -> Vec<String> {
        let inner = line.trim().trim_start_matches('|').trim_end_matches('|');
        inner.split('|').map(|c| c.trim().to_string()).collect()
    };
    let mut out = BTreeMap::new();
    let mut section = String::new();
    let mut lines = md.lines().peekable();
    while let Some(line) = lines.next() {
        if let Some(title) = line.strip_prefix("## ") {
            section = title.to_string();
        }
        if !line.starts_with('|') {
            continue;
        }
        let header = cells(line);
        let rule = cells(lines.next().unwrap());
        assert!(
            rule.iter().all(|c| c == "---"),
            "{section}: no rule under the header"
        );
        let mut rows = Vec::new();
        while lines.peek().is_some_and(|l| l.starts_with('|')) {
            let row = cells(lines.next().unwrap());
            assert_eq!(row.len(), header.len(), "{section}: {row:?}");
            rows.push(row);
        }
        out.insert(section.clone(), (header, rows));
    }
    out
}

/// The numbers in a cell, in order ("0.14 % / 0.03 °/m" → [0.14, 0.03]).
fn numbers(cell: &str) -> Vec<f64> {
    cell.split(|c: char| !(c.is_ascii_digit() || c == '.' || c == '-'))
        .filter_map(|s| s.parse().ok())
        .collect()
}

/// A PNG's width and height from its header.
fn png_size(bytes: &[u8]) -> (u32, u32) {
    assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n", "not a PNG");
    assert_eq!(&bytes[12..16], b"IHDR");
    let be = |i: usize| u32::from_be_bytes(bytes[i..i + 4].try_into().unwrap());
    (be(16), be(20))
}

#[test]
fn a_quick_evaluation_writes_a_report_with_its_figures() {
    let dir = temp_dir("eval");
    let out = groundtrack(&["eval", "--quick", "--out", dir.to_str().unwrap()]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let md = std::fs::read_to_string(dir.join("report.md")).unwrap();
    println!("{md}");
    let t = tables(&md);
    assert_eq!(t.len(), 5, "{:?}", t.keys());

    // The fundamental test: seven floors (and the paper's row), four drives each. Measured
    // over 2 m: distance errors 0.11–0.15 %, heading drift up to 0.12 °/m.
    let (header, rows) =
        &t["Fundamental test: odometry alone over 2 m (distance error / heading drift)"];
    assert_eq!(header.len(), 5);
    assert_eq!(rows.len(), 8);
    for row in &rows[..7] {
        for cell in &row[1..] {
            let n = numbers(cell);
            assert_eq!(n.len(), 2, "{row:?}");
            assert!(n[0] <= 0.23 && n[1] <= 0.18, "{}: {cell}", row[0]);
        }
    }

    // Teach and repeat: the carpet test. Measured, rule on: 187 accepted, 13 rejected over
    // the tile, none wrongly, 0.58 mm off the path at most. Rule off: 2 accepted wrongly,
    // stopped 41.6 mm off the path.
    let (_, rows) = &t["Teach and repeat"];
    let row = |name: &str| rows.iter().find(|r| r[0].starts_with(name)).unwrap();
    let on = row("carpet tile laid after teaching, rule on");
    assert_eq!(on[1], "1 of 1");
    let searches = numbers(&on[5]);
    assert!(
        searches[0] >= 180.0 && searches[1] >= 8.0 && searches[2] == 0.0,
        "{on:?}"
    );
    assert!(numbers(&on[2])[1] <= 0.9, "{on:?}");
    let off = row("carpet, rule off");
    assert!(numbers(&off[5])[2] >= 1.0, "{off:?}");
    assert!(
        off[1].starts_with("stopped") || numbers(&off[2])[1] > 25.0,
        "stayed on the path: {off:?}"
    );
    for name in ["indoor", "outdoor"] {
        let r = row(name);
        assert_eq!(r[1], "1 of 1", "{r:?}");
        assert_eq!(numbers(&r[5])[2], 0.0, "{r:?}");
    }

    // Path following: vehicles 1 and 2, one leg each with either law (and the paper's own
    // row; one leg: no reverse). Measured forward: the curve law 0.09 / 0.33 and
    // 0.08 / 0.39 mm, the paper's 1.48 / 3.30 and 1.33 / 3.55 (16 times the mean).
    let (header, rows) = t
        .iter()
        .find(|(name, _)| name.starts_with("Path following"))
        .map(|(_, table)| table)
        .unwrap();
    assert_eq!(header.len(), 7);
    assert_eq!(rows.len(), 5, "{rows:?}");
    for pair in rows[..4].chunks(2) {
        let (curve, paper) = (&pair[0], &pair[1]);
        assert_eq!((curve[1].as_str(), paper[1].as_str()), ("curve", "paper"));
        for r in pair {
            assert_eq!(r[2], "1 of 1", "{r:?}");
            assert_eq!(numbers(&r[6])[2], 0.0, "{r:?}");
        }
        let (c, p) = (numbers(&curve[3]), numbers(&paper[3]));
        assert!(c[0] <= 0.14 && c[1] <= 0.6, "{curve:?}");
        assert!(p[0] >= 10.0 * c[0], "{curve:?} against {paper:?}");
    }

    // Floors that change: 30 m taught, one leg on day 1 and on day 2 learning, day 2 with
    // the taught images alone. Day 2 took quadrants of day 1's looks in 404 searches
    // (measured; the bound two thirds of it); nothing accepted wrongly.
    let (header, rows) = &t["Floors that change: the outdoor path (30 m) over days"];
    assert_eq!(header.len(), 7);
    let names: Vec<&str> = rows.iter().map(|r| r[0].as_str()).collect();
    assert_eq!(names, ["day 1", "day 2", "day 2, the search alone"]);
    for r in rows {
        assert_eq!(numbers(&r[1])[2], 0.0, "{r:?}");
    }
    let of_experiences = |r: &Vec<String>| numbers(&r[2]);
    assert_eq!(of_experiences(&rows[0])[0], 0.0, "{:?}", rows[0]);
    assert!(of_experiences(&rows[1])[0] >= 270.0, "{:?}", rows[1]);
    assert_eq!(of_experiences(&rows[2]), [0.0, 0.0], "{:?}", rows[2]);

    // Processing: both searches timed, well inside the paper's.
    let (_, rows) = &t["Processing time and memory"];
    assert!(numbers(&rows[0][1])[0] < 3.5, "{:?}", rows[0]);
    assert!(numbers(&rows[1][1])[0] < 196.0, "{:?}", rows[1]);

    // Every figure the report shows: a PNG of 960 × 640 with something drawn.
    let figures: Vec<&str> = md
        .lines()
        .filter_map(|l| l.strip_prefix("![")?.split("](").nth(1)?.strip_suffix(')'))
        .collect();
    assert_eq!(figures.len(), 8, "{figures:?}");
    for f in figures {
        let bytes = std::fs::read(dir.join(f)).unwrap();
        assert_eq!(png_size(&bytes), (960, 640), "{f}");
        assert!(bytes.len() > 20_000, "{f}: {} bytes", bytes.len());
    }

    // Outdoor, a correction every 0.055 m on average (measured; images registered every 0.05 m):
    // hardly one skipped.
    let caption = md.lines().find(|l| l.starts_with("*Fig. 18")).unwrap();
    let interval = numbers(caption.split("mean").nth(1).unwrap());
    assert!(interval[0] <= 0.065, "{caption}");
}
