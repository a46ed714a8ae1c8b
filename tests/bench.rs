//! `lightsum bench` and the debug views, through the binary.

use crate::common;

use common::{lightsum, lightsum_with};
use std::path::{Path, PathBuf};
use std::process::Output;

fn read_json(path: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

fn stdout(o: &Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned()
}

const PASSES: [&str; 6] = ["frame", "gbuffer", "cull", "shade", "tonemap", "readback"];

fn tmp(name: &str) -> PathBuf {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("bench");
    std::fs::create_dir_all(&dir).unwrap();
    let p = dir.join(name);
    let _ = std::fs::remove_file(&p);
    p
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

#[test]
fn bench_writes_json_csv_and_plot() {
    let (json, csv, plot) = (tmp("b.json"), tmp("b.csv"), tmp("b.svg"));
    let o = lightsum(&[
        "bench",
        "--lights",
        "64,512",
        "--resolution",
        "64x48,48x32",
        "--culling",
        "naive,tiled,clustered",
        "--distribution",
        "uniform,clustered",
        "--frames",
        "2",
        "--warmup",
        "1",
        "--json",
        json.to_str().unwrap(),
        "--csv",
        csv.to_str().unwrap(),
        "--plot",
        plot.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(!stderr(&o).contains("validation:"), "{}", stderr(&o));
    let report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    let records = report["records"].as_array().unwrap();
    assert_eq!(records.len(), 2 * 2 * 3 * 2, "one record per configuration");
    assert!(report["roofline_gflops"].as_f64().unwrap() > 0.0);
    for key in ["device", "driver", "vulkan", "build"] {
        assert!(!report[key].as_str().unwrap().is_empty(), "{key}");
    }
    for r in records {
        let lights = r["lights"].as_u64().unwrap();
        let mean = r["mean_lights_per_pixel"].as_f64().unwrap();
        let max = r["max_lights_per_pixel"].as_u64().unwrap();
        assert!(
            r["frame_ms"]["min"].as_f64().unwrap() <= r["frame_ms"]["median"].as_f64().unwrap()
        );
        assert!(
            r["frame_ms"]["median"].as_f64().unwrap() <= r["frame_ms"]["p95"].as_f64().unwrap()
        );
        assert!(r["pairs_per_second"].as_f64().unwrap() > 0.0);
        if r["culling"] == "naive" {
            assert_eq!(max, lights, "naive sums every light");
            assert!((mean - lights as f64).abs() < 1e-9);
        } else {
            assert!(max <= lights && r["list_entries"].as_u64().unwrap() > 0);
        }
    }
    let text = std::fs::read_to_string(&csv).unwrap();
    let mut lines = text.lines();
    assert_eq!(
        lines.next().unwrap(),
        lightsum::bench::CSV_COLUMNS.join(",")
    );
    assert_eq!(lines.count(), records.len());
    let svg = std::fs::read_to_string(&plot).unwrap();
    assert!(
        svg.starts_with("<svg")
            && svg.contains("naive 64x48 uniform")
            && svg.contains("clustered 48x32 clustered")
    );
}

#[test]
fn a_run_against_itself_is_within_noise() {
    let json = tmp("self.json");
    let o = lightsum(&[
        "bench",
        "--lights",
        "64,256",
        "--resolution",
        "48x32",
        "--culling",
        "naive,tiled",
        "--frames",
        "3",
        "--repeat",
        "2",
        "--json",
        json.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let report = read_json(&json);
    assert_eq!(report["rounds"], 2);
    let records = report["records"].as_array().unwrap();
    assert_eq!(records.len(), 4);
    for r in records {
        assert_eq!(
            (r["rounds"].as_u64(), r["frames"].as_u64()),
            (Some(2), Some(6))
        );
        for p in PASSES {
            let frames = r["per_frame_ms"][p].as_array().unwrap();
            assert_eq!(frames.len(), 6, "{p}: the frames of both rounds");
            let median = r[format!("{p}_ms")]["median"].as_f64().unwrap();
            assert!(frames.iter().any(|f| f.as_f64() == Some(median)), "{p}");
            let spread = &r["round_spread"][p];
            let (min, max) = (
                spread["min"].as_f64().unwrap(),
                spread["max"].as_f64().unwrap(),
            );
            assert!(min <= max && min > 0.0, "{p}: {spread}");
        }
    }

    // The same report against itself: a ratio of exactly 1 and an interval around it
    // everywhere, so --fail-if-slower passes.
    let (cmp, csv, plot) = (
        tmp("self-cmp.json"),
        tmp("self-cmp.csv"),
        tmp("self-cmp.svg"),
    );
    let o = lightsum(&[
        "bench",
        "--from",
        json.to_str().unwrap(),
        "--baseline",
        json.to_str().unwrap(),
        "--fail-if-slower",
        "5",
        "--json",
        cmp.to_str().unwrap(),
        "--csv",
        csv.to_str().unwrap(),
        "--plot",
        plot.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let out = stdout(&o);
    assert_eq!(out.matches("within noise").count(), 4, "{out}");
    let report = read_json(&cmp);
    let b = &report["baseline"];
    assert_eq!(b["matched"], 4);
    assert_eq!(b["resamples"], 2000);
    assert!(b["only_in_baseline"].as_array().unwrap().is_empty());
    assert!(b["only_in_this_run"].as_array().unwrap().is_empty());
    assert!(b["warnings"].as_array().unwrap().is_empty(), "{b}");
    for r in report["records"].as_array().unwrap() {
        for p in PASSES {
            let c = &r["vs_baseline"][p];
            assert_eq!(c["ratio"].as_f64(), Some(1.0), "{p}: {c}");
            assert!(c["ci_low"].as_f64().unwrap() <= 1.0, "{p}: {c}");
            assert!(c["ci_high"].as_f64().unwrap() >= 1.0, "{p}: {c}");
            assert_eq!(c["verdict"], "within_noise", "{p}: {c}");
        }
    }
    let text = std::fs::read_to_string(&csv).unwrap();
    let header: Vec<&str> = text.lines().next().unwrap().split(',').collect();
    assert_eq!(header, lightsum::bench::CSV_COLUMNS);
    let col = |name: &str| header.iter().position(|c| *c == name).unwrap();
    for line in text.lines().skip(1) {
        let fields: Vec<&str> = line.split(',').collect();
        assert_eq!(fields.len(), header.len());
        assert_eq!(fields[col("rounds")], "2");
        assert_eq!(fields[col("frame_ratio")], "1.0000");
        for p in PASSES {
            assert_eq!(fields[col(&format!("{p}_verdict"))], "within_noise");
        }
    }
    let svg = std::fs::read_to_string(&plot).unwrap();
    assert!(
        svg.contains("dashed: self.json") && svg.contains("\nbaseline\n"),
        "the baseline's lines are dashed and said to be"
    );

    // Configurations present in only one of the runs are named.
    let mut edited = read_json(&json);
    let recs = edited["records"].as_array_mut().unwrap();
    recs.remove(0); // 64 lights naive
    recs[0]["lights"] = 999.into(); // was 64 lights tiled
    let edited_path = tmp("self-edited.json");
    std::fs::write(&edited_path, edited.to_string()).unwrap();
    let o = lightsum(&[
        "bench",
        "--from",
        json.to_str().unwrap(),
        "--baseline",
        edited_path.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let out = stdout(&o);
    assert!(
        out.contains("only in the baseline: default 999 lights 48x32 tiled uniform"),
        "{out}"
    );
    assert!(
        out.contains("only in this run:     default 64 lights 48x32 naive uniform"),
        "{out}"
    );
    assert!(
        out.contains("only in this run:     default 64 lights 48x32 tiled uniform"),
        "{out}"
    );
    assert_eq!(out.matches("within noise").count(), 2, "{out}");
}

#[test]
fn a_slowed_pass_is_reported_slower() {
    let sweep = [
        "bench",
        "--lights",
        "64",
        "--resolution",
        "96x64",
        "--culling",
        "tiled",
        "--frames",
        "5",
    ];
    let base = tmp("slow-base.json");
    let o = lightsum(&[&sweep[..], &["--json", base.to_str().unwrap()]].concat());
    assert!(o.status.success(), "{}", stderr(&o));
    // The test-only hook: every frame dispatches the (idempotent) tonemap pass 20 times.
    let slow = tmp("slow.json");
    let o = lightsum_with(
        &[
            &sweep[..],
            &[
                "--baseline",
                base.to_str().unwrap(),
                "--fail-if-slower",
                "5",
                "--json",
                slow.to_str().unwrap(),
            ],
        ]
        .concat(),
        &[("LIGHTSUM_TEST_SLOW_PASS", "tonemap:20")],
    );
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(!err.contains("validation:"), "{err}");
    assert!(
        err.contains("slower than the baseline by more than 5 %")
            && err.contains("default 64 lights 96x64 tiled uniform: tonemap"),
        "{err}"
    );
    // The table's verdict names the pass among the slower ones (others may join them
    // when the machine is busy).
    let out = stdout(&o);
    let verdict = out
        .lines()
        .find(|l| l.starts_with("64 lights 96x64 tiled uniform"))
        .and_then(|l| l.split("  ").last())
        .map(str::trim)
        .unwrap_or_default();
    assert!(
        verdict.starts_with("slower") && verdict.split(';').next().unwrap().contains("tonemap"),
        "{out}"
    );
    let report = read_json(&slow);
    let t = &report["records"][0]["vs_baseline"]["tonemap"];
    assert_eq!(t["verdict"], "slower", "{t}");
    // New over old: twenty dispatches against one, not one against twenty.
    assert!(t["ratio"].as_f64().unwrap() > 3.0, "{t}");
    assert!(t["ci_low"].as_f64().unwrap() > 1.05, "{t}");
    // The other way round the pass is faster.
    let back = tmp("slow-back.json");
    let o = lightsum(&[
        "bench",
        "--from",
        base.to_str().unwrap(),
        "--baseline",
        slow.to_str().unwrap(),
        "--json",
        back.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let t = &read_json(&back)["records"][0]["vs_baseline"]["tonemap"];
    assert_eq!(t["verdict"], "faster", "{t}");
    assert!(t["ratio"].as_f64().unwrap() < 1.0 / 3.0, "{t}");
}

#[test]
fn bench_rejects_bad_sweeps() {
    for (args, needle) in [
        (vec!["--resolution", "0x5"], "0x5"),
        (vec!["--lights", "0"], "--lights"),
        (vec!["--culling", "magic"], "magic"),
        (vec!["--plot", "/tmp/x.png"], ".svg"),
        (vec!["--epsilon", "0"], "--epsilon"),
        (vec!["--json", "/no/such/dir/b.json"], "folder"),
        (vec!["--fail-if-slower", "5"], "--baseline"),
        (vec!["--baseline", "/no/such/old.json"], "/no/such/old.json"),
        (
            vec!["--baseline", "Cargo.toml"],
            "not a `lightsum bench --json` report",
        ),
        (vec!["--from", "Cargo.toml"], "--from"),
        (vec!["--repeat", "0"], "--repeat"),
    ] {
        let mut all = vec![
            "bench",
            "--lights",
            "8",
            "--resolution",
            "8x8",
            "--frames",
            "1",
        ];
        all.extend(args.iter().copied());
        let o = lightsum(&all);
        assert_eq!(o.status.code(), Some(2), "{all:?}: {}", stderr(&o));
        assert!(stderr(&o).contains(needle), "{all:?}: {}", stderr(&o));
    }
}

#[test]
fn views_and_culling_from_the_command_line() {
    let count = tmp("count.png");
    let o = lightsum(&[
        "render",
        "--lights",
        "3000",
        "--culling",
        "clustered",
        "--view",
        "light-count",
        "-o",
        count.to_str().unwrap(),
        "--width",
        "96",
        "--height",
        "54",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let img = image::open(&count).unwrap().to_rgb8();
    assert_eq!(
        img.dimensions(),
        (96, 54 + 28),
        "the heat map has a legend strip"
    );
    let distinct: std::collections::HashSet<[u8; 3]> = img.pixels().map(|p| p.0).collect();
    assert!(distinct.len() > 20, "a heat map, not a flat image");
    for view in ["position", "normal", "material", "depth"] {
        let out = tmp(&format!("{view}.png"));
        let o = lightsum(&[
            "render",
            "--view",
            view,
            "-o",
            out.to_str().unwrap(),
            "--width",
            "64",
            "--height",
            "36",
        ]);
        assert!(o.status.success(), "{view}: {}", stderr(&o));
        let img = image::open(&out).unwrap().to_rgb8();
        let distinct: std::collections::HashSet<[u8; 3]> = img.pixels().map(|p| p.0).collect();
        assert!(distinct.len() > 5, "{view}: {} colours", distinct.len());
    }
    let o = lightsum(&[
        "render",
        "--view",
        "depth",
        "-o",
        tmp("d.exr").to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(2));
    let o = lightsum(&[
        "render",
        "--epsilon",
        "-1",
        "--culling",
        "tiled",
        "-o",
        tmp("e.png").to_str().unwrap(),
        "--width",
        "8",
        "--height",
        "8",
    ]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
}

/// The tile-bounds pass reduces each block with subgroup operations where a subgroup
/// holds a block's row (llvmpipe's 8 lanes, every desktop GPU) and through shared
/// memory elsewhere; the test hook makes this device take the second path. Both
/// must give the same boxes and normal bounds, so the same lists, and the lists must
/// hold every light that reaches a pixel (the tiled frame equals naive's).
#[test]
fn tile_bounds_give_the_same_lists_through_shared_memory() {
    let run = |name: &str, env: &[(&str, &str)]| {
        let json = tmp(name);
        let o = lightsum_with(
            &[
                "bench",
                "--lights",
                "512",
                "--resolution",
                "200x120",
                "--culling",
                "naive,tiled",
                "--frames",
                "1",
                "--warmup",
                "0",
                "--quiet",
                "--json",
                json.to_str().unwrap(),
            ],
            env,
        );
        assert!(o.status.success(), "{}", stderr(&o));
        assert!(!stderr(&o).contains("validation:"), "{}", stderr(&o));
        let r = read_json(&json)["records"][1].clone();
        assert_eq!(r["culling"], "tiled", "{r}");
        r
    };
    // With the facing test forced on, so that the blocks' normal bounds are reduced
    // both ways too; and once off, which must list more.
    let facing = ("LIGHTSUM_TEST_FACING", "on");
    let subgroup = run("bounds-subgroup.json", &[facing]);
    let shared = run(
        "bounds-shared.json",
        &[("LIGHTSUM_TEST_SHARED_BOUNDS", "1"), facing],
    );
    let unfaced = run("bounds-unfaced.json", &[("LIGHTSUM_TEST_FACING", "off")]);
    let entries = subgroup["list_entries"].as_u64().unwrap();
    assert!(entries > 512, "{subgroup}");
    assert_eq!(shared["list_entries"].as_u64(), Some(entries), "{shared}");
    let listed = |r: &serde_json::Value| r["mean_lights_per_pixel"].as_f64().unwrap();
    assert_eq!(listed(&shared), listed(&subgroup), "{shared}");
    assert!(
        listed(&subgroup) < 0.9 * listed(&unfaced),
        "{subgroup} against {unfaced}"
    );
    for r in [&subgroup, &shared, &unfaced] {
        assert!(r["error_vs_naive"]["max"].as_f64().unwrap() < 1e-3, "{r}");
    }
}
