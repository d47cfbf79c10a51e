//! Invalid recipes kept as data: each `tests/invalid/<name>.toml` must fail `stylfab check`
//! with exit code 2 and print exactly `<name>.expected`.

use std::process::Command;

mod common;

#[test]
fn invalid_recipes_report_every_problem_with_its_position() {
    let dir = common::repo().join("tests/invalid");
    let update = std::env::var_os("UPDATE_GOLDEN").is_some_and(|v| v == "1");
    let cases = common::files_with_extension(&dir, "toml");
    assert!(
        cases.len() >= 8,
        "expected the invalid-recipe cases in {}",
        dir.display()
    );
    let mut failures = Vec::new();
    for case in cases {
        let name = case.file_name().unwrap().to_str().unwrap();
        let out = Command::new(common::bin())
            .current_dir(&dir)
            .args(["check", name])
            .output()
            .unwrap();
        let stderr = String::from_utf8(out.stderr).unwrap();
        let expected_path = case.with_extension("expected");
        if update {
            std::fs::write(&expected_path, &stderr).unwrap();
            continue;
        }
        if out.status.code() != Some(2) {
            failures.push(format!("{name}: exit code {:?}, expected 2", out.status.code()));
        }
        let expected = std::fs::read_to_string(&expected_path).unwrap_or_default();
        if stderr != expected {
            failures.push(format!(
                "{name}: stderr differs\n--- expected\n{expected}--- actual\n{stderr}"
            ));
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n\n"));
}
