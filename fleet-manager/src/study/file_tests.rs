use std::path::Path;

use super::*;

fn study(text: &str) -> Result<Study, BadInput> {
    parse(text, Path::new("/s/studies/gains.toml"))
}

fn refused(text: &str, words: &[&str]) {
    let e = study(text).expect_err("refused").0;
    for w in words {
        assert!(e.contains(w), "{w:?} in {e:?}");
    }
    assert!(e.starts_with("/s/studies/gains.toml: "), "{e}");
}

const BASE: &str = "[study]\nscenario = \"../configs/demo.toml\"\nseeds = [1, 2]\n";

#[test]
fn a_grid_varies_the_last_key_fastest_in_the_files_order() {
    let s = study(&format!(
        "{BASE}[vary]\n\"controller.parking.k2\" = [1.0, 2.0, 3.0]\n\
         controller.parking.k1 = {{ from = 0.5, to = 1.5, count = 2 }}\n"
    ))
    .unwrap();
    assert_eq!(s.name, "gains", "the file's stem");
    assert_eq!(s.scenario, Path::new("/s/studies/../configs/demo.toml"));
    let keys: Vec<&str> = s.vary.iter().map(|(k, _)| k.as_str()).collect();
    assert_eq!(
        keys,
        ["controller.parking.k2", "controller.parking.k1"],
        "file order"
    );
    assert_eq!(s.cells(), 6);
    let cell = |i| {
        s.cell(i)
            .into_iter()
            .map(|v| v.to_string())
            .collect::<Vec<_>>()
    };
    assert_eq!(cell(0), ["1.0", "0.5"]);
    assert_eq!(cell(1), ["1.0", "1.5"]);
    assert_eq!(cell(5), ["3.0", "1.5"]);
    assert_eq!(s.metrics, Metric::ALL.to_vec());
}

#[test]
fn zipped_lists_go_together_and_must_be_as_long() {
    let s = study(&format!(
        "{BASE}[study.x]\n[vary]\na.b = [1, 2]\nc.d = [\"p\", \"q\"]\n"
    ));
    assert!(s.is_err(), "unknown key in [study]");
    let text = BASE.replace("seeds", "combine = \"zip\"\nseeds")
        + "[vary]\na.b = [1, 2]\nc.d = [\"p\", \"q\"]\n";
    let s = study(&text).unwrap();
    assert_eq!(s.cells(), 2);
    assert_eq!(
        s.cell(1).iter().map(|v| v.to_string()).collect::<Vec<_>>(),
        ["2", "q"]
    );
    refused(
        &(BASE.replace("seeds", "combine = \"zip\"\nseeds") + "[vary]\na.b = [1, 2]\nc.d = [3]\n"),
        &["vary.c.d", "1 values", "as long"],
    );
}

#[test]
fn ranges_by_step_and_count_give_tidy_values() {
    let s = study(&format!(
        "{BASE}[vary]\na = {{ from = 0.1, to = 0.5, step = 0.1 }}\nb = {{ from = 2, to = 8, step = 3 }}\n"
    ))
    .unwrap();
    let a: Vec<String> = s.vary[0].1.iter().map(ToString::to_string).collect();
    assert_eq!(a, ["0.1", "0.2", "0.3", "0.4", "0.5"]);
    assert_eq!(s.vary[1].1, [Value::Int(2), Value::Int(5), Value::Int(8)]);
}

#[test]
fn seeds_are_a_list_or_a_run_of_them() {
    let s = study(&BASE.replace("[1, 2]", "{ from = 5, count = 3 }")).unwrap();
    assert_eq!(s.seeds, [5, 6, 7]);
    refused(
        &BASE.replace("[1, 2]", "[]"),
        &["study.seeds", "at least one"],
    );
    refused(&BASE.replace("[1, 2]", "[1, 1]"), &["study.seeds", "twice"]);
    refused(
        &BASE.replace("[1, 2]", "[-3]"),
        &["study.seeds", "negative"],
    );
    refused(
        &BASE.replace("[1, 2]", "[1.5]"),
        &["study.seeds", "whole number"],
    );
}

#[test]
fn every_mistake_names_its_key() {
    refused(&format!("{BASE}[vary]\na = 3\n"), &["vary.a", "one value"]);
    refused(&format!("{BASE}[vary]\na = []\n"), &["vary.a", "no values"]);
    refused(&format!("{BASE}[vary]\na = [1, 1]\n"), &["vary.a", "twice"]);
    refused(
        &format!("{BASE}[vary]\na = {{ from = 1, to = 2 }}\n"),
        &["vary.a", "count` or `step"],
    );
    refused(
        &format!("{BASE}[vary]\na = {{ from = 1, to = 2, step = -1 }}\n"),
        &["vary.a", "never gets"],
    );
    refused(
        &format!("{BASE}[vary]\na = {{ from = 1, to = 2, by = 1 }}\n"),
        &["vary.a", "`by`"],
    );
    refused(&format!("{BASE}[vary]\na = [[1]]\n"), &["vary.a", "array"]);
    refused(
        &format!("{BASE}[vary]\n\"scenario.seed\" = [1, 2]\n"),
        &["vary.scenario.seed", "[study] seeds"],
    );
    refused(
        &format!("{BASE}[vary]\na = [1, 2]\n[set]\na = 3\n"),
        &["set.a", "also in [vary]"],
    );
    refused(
        &BASE.replace("seeds", "metrics = [\"speed\"]\nseeds"),
        &["study.metrics", "\"speed\"", "makespan_s"],
    );
    refused(
        &BASE.replace("seeds", "jobs = 0\nseeds"),
        &["study.jobs", "1 to 1024"],
    );
    refused(
        &BASE.replace("seeds", "name = \"a b\"\nseeds"),
        &["study.name", "letters"],
    );
    refused("[study]\nseeds = [1]\n", &["scenario"]);
    refused(
        &BASE.replace("seeds", "metrics = [\"done\", \"done\"]\nseeds"),
        &["study.metrics", "done twice"],
    );
    refused(
        &format!("{BASE}[vary]\n\"timing.mode\" = [\"realtime\", \"lockstep\"]\n"),
        &["vary.timing.mode", "lockstep"],
    );
    refused(
        &format!("{BASE}[vary]\n\"scenario.name\" = [\"a\", \"new\\nline\"]\n"),
        &["vary.scenario.name", "control character"],
    );
    refused(
        &format!("{BASE}[vary]\na = {{ from = 1, to = 1000, count = 1000 }}\nb = {{ from = 1, to = 1000, count = 1000 }}\n"),
        &["vary", "over the limit"],
    );
}

#[test]
fn the_metrics_asked_for_are_the_ones_tabulated() {
    let s =
        study(&BASE.replace("seeds", "metrics = [\"makespan_s\", \"collisions\"]\nseeds")).unwrap();
    assert_eq!(s.metrics, [Metric::Makespan, Metric::Collisions]);
    assert_eq!(s.jobs, None);
}

#[test]
fn every_shipped_study_reads_and_each_of_its_runs_resolves() {
    let folder = Path::new(env!("CARGO_MANIFEST_DIR")).join("../studies");
    let mut seen = 0;
    for entry in std::fs::read_dir(&folder).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().is_none_or(|e| e != "toml") {
            continue;
        }
        let s = load(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        let plan = crate::study::runs::plan(&s);
        assert_eq!(plan.len(), s.cells() * s.seeds.len());
        for run in &plan {
            assert!(
                run.frozen.is_ok(),
                "{}: {}: {:?}",
                path.display(),
                run.name,
                run.frozen
            );
        }
        seen += 1;
    }
    assert!(seen >= 1, "studies/ has no study");
}
