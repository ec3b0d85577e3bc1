//! The README's test commands are what CI runs, and a test that needs an outside part is
//! visible as "ignored" in cargo's summary instead of passing unseen (issue 25).

use std::path::Path;

fn root_file(name: &str) -> String {
    let p = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../..")
        .join(name);
    std::fs::read_to_string(&p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

/// The commands of the README's "The tests:" block, without comments and leading
/// `VAR=value` settings.
fn readme_test_commands() -> Vec<String> {
    let readme = root_file("README.md");
    let block = readme
        .split_once("The tests")
        .and_then(|(_, rest)| rest.split_once("```sh\n"))
        .and_then(|(_, rest)| rest.split_once("```"))
        .map(|(block, _)| block)
        .expect("README: a ```sh block after \"The tests\"");
    block
        .lines()
        .map(|l| l.split('#').next().unwrap_or("").trim())
        .filter(|l| !l.is_empty())
        .map(|l| {
            l.split_whitespace()
                .skip_while(|w| w.contains('=') && !w.starts_with('-'))
                .collect::<Vec<_>>()
                .join(" ")
        })
        .collect()
}

#[test]
fn ci_runs_the_readmes_test_commands() {
    let commands = readme_test_commands();
    assert!(
        commands.iter().any(|c| c == "cargo test --workspace"),
        "{commands:?}"
    );
    assert!(
        commands.iter().any(|c| c.contains("--ignored")),
        "the README names no command for the ignored (outside-part) tests: {commands:?}"
    );
    let ci = root_file(".ci/run");
    let ci_lines: Vec<&str> = ci.lines().map(str::trim).collect();
    for c in &commands {
        assert!(
            ci_lines.contains(&c.as_str()),
            ".ci/run does not run the README's test command `{c}`"
        );
    }
}

/// Every `#[ignore]` of tests/cli is an outside-part test named `external_*` (the filter
/// the README's and CI's command selects) with its reason, so none is left out of CI.
#[test]
fn every_ignored_cli_test_is_an_external_test_with_a_reason() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../tests/cli");
    let mut found = 0;
    for entry in std::fs::read_dir(&dir).unwrap() {
        let path = entry.unwrap().path();
        let text = std::fs::read_to_string(&path).unwrap();
        let lines: Vec<&str> = text.lines().collect();
        for (i, l) in lines.iter().enumerate() {
            if !l.trim_start().starts_with("#[ignore") {
                continue;
            }
            found += 1;
            assert!(
                l.contains("= \"needs "),
                "{}:{}: an ignore without a `needs ...` reason",
                path.display(),
                i + 1
            );
            let next = lines.get(i + 1).copied().unwrap_or("");
            assert!(
                next.trim_start().starts_with("fn external_"),
                "{}:{}: an ignored test not named external_*: {next}",
                path.display(),
                i + 2
            );
        }
    }
    assert_eq!(found, 4, "the python reader, SALib and the two Slurm tests");
}
