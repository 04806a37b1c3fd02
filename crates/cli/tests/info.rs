//! `firefront info`: its JSON carries the method table, the UAV types and the seed ranges that
//! scripts (`python -m firefront.sweep`) read instead of restating them, and agrees with what
//! the other commands do (eval's default first seed); its text and help name the same.

use std::process::Command;

fn firefront(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_firefront")).args(args).output().expect("the binary runs")
}

fn info_json() -> serde_json::Value {
    let out = firefront(&["info", "--json"]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    serde_json::from_slice(&out.stdout).expect("one JSON object")
}

#[test]
fn json_lists_the_methods_with_their_team_rules() {
    let v = info_json();
    let methods = v["methods"].as_array().unwrap();
    let names: Vec<&str> = methods.iter().map(|m| m["name"].as_str().unwrap()).collect();
    assert_eq!(names, ["msta", "indi", "joint", "vdn", "qmix"]);
    let with = |flag: &str| -> Vec<&str> {
        methods.iter().filter(|m| m[flag].as_bool().unwrap()).map(|m| m["name"].as_str().unwrap()).collect()
    };
    // Paper Table 3: only MSTA trains alone; INDI and JOINT models are tied to their team size.
    assert_eq!(with("trains_alone"), ["msta"]);
    assert_eq!(with("any_team_size"), ["msta", "vdn", "qmix"]);
    let kinds: Vec<(&str, u64)> = v["uav_kinds"]
        .as_array()
        .unwrap()
        .iter()
        .map(|k| (k["name"].as_str().unwrap(), k["actions"].as_u64().unwrap()))
        .collect();
    assert_eq!(kinds, [("fixed-wing", 2), ("multi-copter", 4)]);
}

#[test]
fn json_seed_ranges_are_disjoint_and_eval_starts_at_the_test_range() {
    let v = info_json();
    let range = |name: &str| {
        let r: Vec<u64> = v["seeds"][name].as_array().unwrap().iter().map(|x| x.as_u64().unwrap()).collect();
        assert!(r.len() == 2 && r[0] < r[1], "seeds.{name}: {r:?}");
        r[0]..r[1]
    };
    let (train, validation, test) = (range("train"), range("validation"), range("test"));
    for (a, b) in [(&train, &validation), (&train, &test), (&validation, &test)] {
        assert!(a.end <= b.start || b.end <= a.start, "{a:?} overlaps {b:?}");
    }
    let out = firefront(&["eval", "--policy", "still", "--episodes", "1", "--json", "--threads", "1"]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let eval: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(eval["first_seed"].as_u64(), Some(test.start));
}

#[test]
fn text_and_help_name_the_same_things() {
    let out = firefront(&["info"]);
    assert!(out.status.success());
    let text = String::from_utf8(out.stdout).unwrap();
    let v = info_json();
    for m in v["methods"].as_array().unwrap().iter().chain(v["uav_kinds"].as_array().unwrap()) {
        assert!(text.contains(m["name"].as_str().unwrap()), "{text}");
    }
    let test = &v["seeds"]["test"];
    assert!(text.contains(&format!("test       {}..{}", test[0], test[1])), "{text}");
    let help = String::from_utf8(firefront(&["info", "--help"]).stdout).unwrap();
    assert!(help.contains("--json") && help.contains("seed ranges"), "{help}");
}
