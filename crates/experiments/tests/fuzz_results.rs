//! Fuzzed analysis files: a committed `results.json` and `history.json` with arrays cut short
//! and numbers replaced by extreme values. Whatever parses is rendered as a Figure 2 report,
//! summarised (`coevolve-summary` reads these files) and cut in blocks (`coevolve-history`),
//! and none of it may panic.
//!
//! CI runs 256 cases from a fixed seed; `BERTEAM_FUZZ_CASES=10000` runs more.

use berteam_experiments::coevolution::report::markdown;
use berteam_experiments::coevolution::run::History;
use berteam_experiments::coevolution::summary::SeedTargets;
use berteam_experiments::coevolution::timeline;
use berteam_experiments::coevolution::Analysis;
use proptest::prelude::*;
use serde_json::Value;

mod common;
use common::{cases, runner};

/// An edit: which top-level field (a fraction of their count), which of its arrays or
/// numbers (a fraction of theirs), and what to do there.
#[derive(Debug, Clone)]
struct Edit {
    field: f64,
    at: f64,
    what: What,
}

#[derive(Debug, Clone, Copy)]
enum What {
    /// Cut an array to a fraction of its length.
    Cut(f64),
    /// Replace a number by the [`number`] this fraction picks.
    Number(f64),
}

/// Values a hostile or damaged file may hold where a number is expected: integers (for
/// counts and agent indices) and floats.
fn number(pick: f64) -> Value {
    const INTEGERS: [u64; 4] = [0, 7, 1_000_000_000, u64::MAX];
    const FLOATS: [f64; 4] = [-1.0, 0.5, 1e300, -1e300];
    let i = ((pick * 8.0) as usize).min(7);
    if i < 4 {
        Value::from(INTEGERS[i])
    } else {
        serde_json::Number::from_f64(FLOATS[i - 4]).map_or(Value::Null, Value::Number)
    }
}

fn edits() -> impl Strategy<Value = Vec<Edit>> {
    let fraction = || 0.0f64..1.0;
    let what = prop_oneof![
        fraction().prop_map(What::Cut),
        fraction().prop_map(What::Number),
    ];
    let one = (fraction(), fraction(), what).prop_map(|(field, at, what)| Edit { field, at, what });
    prop::collection::vec(one, 1..5)
}

/// The JSON pointers of every array (when `arrays`) or number of `v`, depth first.
fn nodes(v: &Value, arrays: bool, path: &str, out: &mut Vec<String>) {
    if (arrays && v.is_array()) || (!arrays && v.is_number()) {
        out.push(path.to_string());
    }
    match v {
        Value::Array(items) => {
            for (i, x) in items.iter().enumerate() {
                nodes(x, arrays, &format!("{path}/{i}"), out);
            }
        }
        Value::Object(map) => {
            for (k, x) in map {
                let key = k.replace('~', "~0").replace('/', "~1");
                nodes(x, arrays, &format!("{path}/{key}"), out);
            }
        }
        _ => {}
    }
}

fn apply(doc: &Value, edits: &[Edit]) -> Value {
    let mut doc = doc.clone();
    let fields: Vec<String> = doc
        .as_object()
        .expect("an object")
        .keys()
        .cloned()
        .collect();
    let pick = |f: f64, n: usize| ((f * n as f64) as usize).min(n - 1);
    for edit in edits {
        let field = &fields[pick(edit.field, fields.len())];
        let arrays = matches!(edit.what, What::Cut(_));
        let mut found = Vec::new();
        nodes(&doc[field], arrays, &format!("/{field}"), &mut found);
        if found.is_empty() {
            continue;
        }
        let node = doc
            .pointer_mut(&found[pick(edit.at, found.len())])
            .expect("a collected pointer");
        match (edit.what, node) {
            (What::Cut(keep), Value::Array(items)) => {
                items.truncate((keep * items.len() as f64) as usize)
            }
            (What::Number(v), node) => *node = number(v),
            (What::Cut(_), _) => unreachable!("only arrays are collected for a cut"),
        }
    }
    doc
}

fn committed(file: &str) -> Value {
    let run = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../docs/coevolve/study/capture-pp1-s2");
    serde_json::from_slice(&std::fs::read(run.join(file)).unwrap()).unwrap()
}

#[test]
fn damaged_analyses_are_refused_or_reported() {
    let doc = committed("results.json");
    let history: History = serde_json::from_value(committed("history.json")).unwrap();
    let mut runner = runner(5);
    let parsed = std::cell::Cell::new(0u32);
    runner
        .run(&edits(), |edits| {
            let damaged = apply(&doc, &edits);
            if let Ok(analysis) = serde_json::from_value::<Analysis>(damaged) {
                parsed.set(parsed.get() + 1);
                let report = markdown(&analysis);
                prop_assert!(report.starts_with("## Figure 2 analysis"));
                let targets = SeedTargets::of("damaged", &analysis, &history);
                prop_assert_eq!(targets.generation, analysis.generation);
            }
            Ok(())
        })
        .unwrap();
    let undamaged: Analysis = serde_json::from_value(doc).unwrap();
    assert!(markdown(&undamaged).contains("BERTeam's favourite, agent 30"));
    eprintln!("results.json: {} cases, {} parsed", cases(), parsed.get());
    assert!(parsed.get() > 0, "some damaged files still parse");
}

#[test]
fn damaged_histories_are_refused_or_summarised() {
    let analysis: Analysis = serde_json::from_value(committed("results.json")).unwrap();
    // The last 400 generations (and what happened in them) keep every kind of entry and make
    // a case 20 times cheaper than the whole 8,000.
    let mut doc = committed("history.json");
    for (field, key) in [
        ("generations", "generation"),
        ("probes", "generation"),
        ("partners", "generation"),
        ("clones", "generation"),
        ("snapshots", "generation"),
    ] {
        if let Some(items) = doc[field].as_array_mut() {
            items.retain(|x| x[key].as_u64().is_some_and(|g| g >= 7600));
        }
    }
    if let Some(items) = doc["policy_entropy"].as_array_mut() {
        items.retain(|x| x[0].as_u64().is_some_and(|g| g >= 7600));
    }
    let mut runner = runner(6);
    let parsed = std::cell::Cell::new(0u32);
    runner
        .run(&edits(), |edits| {
            if let Ok(history) = serde_json::from_value::<History>(apply(&doc, &edits)) {
                parsed.set(parsed.get() + 1);
                let targets = SeedTargets::of("damaged", &analysis, &history);
                prop_assert!((0.0..=1.0).contains(&targets.decisive_share));
                let table = timeline::markdown(&timeline::blocks(&history, 500));
                prop_assert!(table.starts_with('|'));
            }
            Ok(())
        })
        .unwrap();
    eprintln!("history.json: {} cases, {} parsed", cases(), parsed.get());
    assert!(parsed.get() > 0, "some damaged files still parse");
}
