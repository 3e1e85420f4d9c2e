//! The checked-in corpus of configurations that can never start
//! (`tests/data/corpus/config/*.toml`, each naming the error it must give in `# expect:`
//! lines): the library's one validation path refuses each with that error (file, line, key),
//! `hubwatch config check` exits non-zero with it, and `hubwatch up` refuses before it starts
//! anything (no process, no shared memory, no runtime files).

mod launcher_support;

use std::path::{Path, PathBuf};

use hubwatch::config::Config;
use launcher_support::*;

fn corpus() -> Vec<(PathBuf, String, Vec<String>)> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/corpus/config");
    let mut files: Vec<PathBuf> = std::fs::read_dir(&dir)
        .expect("corpus directory")
        .map(|e| e.expect("entry").path())
        .filter(|p| p.extension().is_some_and(|x| x == "toml"))
        .collect();
    files.sort();
    files
        .into_iter()
        .map(|p| {
            let text = std::fs::read_to_string(&p).expect("corpus file");
            let expect: Vec<String> = text
                .lines()
                .filter_map(|l| l.strip_prefix("# expect: "))
                .map(str::to_string)
                .collect();
            assert!(!expect.is_empty(), "{}: no `# expect:` line", p.display());
            (p, text, expect)
        })
        .collect()
}

#[test]
fn every_corpus_file_is_refused_with_its_error_naming_file_line_and_key() {
    let all = corpus();
    assert!(all.len() >= 20, "corpus shrank: {}", all.len());
    for (path, text, expect) in &all {
        let name = path.file_name().unwrap().to_string_lossy().into_owned();
        let e = match Config::runnable_from_toml_str(text, &name) {
            Ok(_) => panic!("{name}: accepted"),
            Err(e) => e.to_string(),
        };
        assert!(
            e.starts_with(&name),
            "{name}: error does not name the file: {e}"
        );
        for x in expect {
            assert!(e.contains(x.as_str()), "{name}: expected `{x}` in: {e}");
        }
    }
}

#[test]
fn config_check_and_up_refuse_each_before_starting_anything() {
    let _g = serial();
    let s = Scratch::new();
    for (path, _, expect) in corpus() {
        let p = TestPrefix::new();
        let file = path.display().to_string();
        let o = hubwatch(&p, &s, &["config", "check", &file])
            .output()
            .expect("hubwatch runs");
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(!o.status.success(), "config check accepted {file}");
        for x in &expect {
            assert!(
                err.contains(x.as_str()),
                "config check {file}: `{x}` not in {err}"
            );
        }
        let o = hubwatch(
            &p,
            &s,
            &["up", "--plain", "--config", &file, "--duration", "30"],
        )
        .output()
        .expect("hubwatch runs");
        let err = String::from_utf8_lossy(&o.stderr);
        let out = String::from_utf8_lossy(&o.stdout);
        assert!(!o.status.success(), "up accepted {file}");
        assert!(err.contains(expect[0].as_str()), "up {file}: {err}");
        assert!(
            !out.contains("started"),
            "up {file} started something: {out}"
        );
        assert_eq!(p.leftovers(), Vec::<String>::new(), "{file}");
        assert_eq!(s.runtime_leftovers(), Vec::<String>::new(), "{file}");
    }
}

#[test]
fn the_embedded_default_and_the_shipped_examples_build_every_part() {
    Config::load_runnable(None).expect("the embedded default runs");
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    Config::load_runnable(Some(&root.join("hubwatch.toml"))).expect("hubwatch.toml runs");
}
