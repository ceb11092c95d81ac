//! report.html: one self-contained page with every table and figure of a
//! tune, checked as HTML and rendered in a real headless Chromium (Debian's
//! `chromium`; `.ci/run` installs it and sets QUADTUNE_REQUIRE_BROWSER=1,
//! elsewhere a missing browser skips the browser test, saying so).

mod common;
use common::{assert_ok, tune_cmd, write_config};
use std::path::{Path, PathBuf};
use std::process::Command;

/// A small robust tune: every table and figure report.html can hold (Table
/// 6, payload, beyond the paper, held-out, stress, the box plot).
fn small_robust_tune(dir: &Path) -> PathBuf {
    let cfg = write_config(
        dir,
        "small.toml",
        "[sim]\nhorizon = 4.0\n[payload]\nat = 2.0\n[pso]\nparticles = 10\niterations = 2\n\
         [ensemble]\ntraining = 2\nholdout = 3\nstress = true\nmass = [0.9, 1.1]\n",
    );
    let out = dir.join("out");
    assert_ok(&tune_cmd(&cfg, &out, &["--device", "cpu"]));
    out
}

fn images(html: &str) -> Vec<&str> {
    html.split("<img ").skip(1).collect()
}

#[test]
fn the_report_holds_every_table_and_figure_and_nothing_external() {
    let dir = tempfile::tempdir().unwrap();
    let out = small_robust_tune(dir.path());
    let html = std::fs::read_to_string(out.join("report.html")).unwrap();
    for heading in [
        "<h3>Ours</h3>",
        "<h3>Paper (Table 6)</h3>",
        "Tuned scaling gains",
        "Payload test",
        "Beyond the paper",
        "Held-out",
        "Stress",
    ] {
        assert!(html.contains(heading), "report.html lacks {heading}");
    }
    // Every table of table.md, rendered.
    let md = std::fs::read_to_string(out.join("table.md")).unwrap();
    let tables_md = md.lines().filter(|l| l.starts_with("|---")).count();
    assert_eq!(
        html.matches("<table>").count(),
        tables_md,
        "a table of table.md is missing"
    );
    // Every figure the tune wrote, inlined.
    let pngs = std::fs::read_dir(out.join("figures"))
        .unwrap()
        .filter(|e| {
            e.as_ref()
                .unwrap()
                .path()
                .extension()
                .is_some_and(|x| x == "png")
        })
        .count();
    let imgs = images(&html);
    assert_eq!(imgs.len(), pngs, "every PNG of the run is in the page");
    for name in [
        "response_x.png",
        "payload_z_10.png",
        "convergence.png",
        "holdout_cost.png",
    ] {
        assert!(
            out.join("figures").join(name).exists(),
            "{name} not written"
        );
    }
    // One convergence figure per swarm, each captioned with its swarm.
    let swarms = [
        "scaling · PSO · nominal",
        "pid · PSO · nominal",
        "anfis · PSO · nominal",
    ];
    for label in swarms {
        assert!(
            html.contains(&format!("convergence of the swarm {label}")),
            "{label}"
        );
    }
    for space in ["scaling", "pid", "anfis"] {
        let robust = format!("convergence of the swarm {space} · PSO · robust on 2 scenarios");
        assert!(html.contains(&robust), "{robust}");
    }
    for suffix in [
        "",
        "_pid",
        "_anfis",
        "_robust",
        "_robust_pid",
        "_robust_anfis",
    ] {
        let png = out.join(format!("figures/convergence{suffix}.png"));
        let csv = out.join(format!("data/convergence{suffix}.csv"));
        assert!(
            png.exists() && csv.exists(),
            "convergence{suffix} not written"
        );
    }
    for img in &imgs {
        assert!(
            img.contains("src=\"data:image/png;base64,"),
            "not inlined: {}",
            &img[..80]
        );
    }
    // Self-contained: no network, no external file or script.
    for bad in [
        "http://",
        "https://",
        "<link",
        "<script src",
        "src=\"file:",
        "url(",
    ] {
        assert!(
            !html.contains(bad),
            "report.html refers outside itself: {bad}"
        );
    }
}

fn chromium() -> Option<&'static str> {
    ["chromium", "chromium-browser"].into_iter().find(|b| {
        Command::new(b)
            .arg("--version")
            .output()
            .is_ok_and(|o| o.status.success())
    })
}

fn headless(browser: &str, args: &[&str]) -> std::process::Output {
    Command::new(browser)
        .args([
            "--headless",
            "--no-sandbox",
            "--disable-gpu",
            "--disable-dev-shm-usage",
            "--hide-scrollbars",
        ])
        .args(args)
        .output()
        .expect("chromium runs")
}

#[test]
fn the_report_renders_in_headless_chromium() {
    let Some(browser) = chromium() else {
        if std::env::var_os("QUADTUNE_REQUIRE_BROWSER").is_some_and(|v| v == "1") {
            panic!("QUADTUNE_REQUIRE_BROWSER=1 but no chromium on PATH");
        }
        eprintln!("skipped: no chromium on PATH (apt-get install chromium)");
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let out = small_robust_tune(dir.path());
    let page = out.join("report.html");
    let url = format!("file://{}", page.display());
    let html = std::fs::read_to_string(&page).unwrap();
    let n = images(&html).len();

    // Loaded: the page's own script saw every image decode and no error.
    let o = headless(
        browser,
        &["--virtual-time-budget=10000", "--dump-dom", &url],
    );
    assert!(
        o.status.success(),
        "chromium failed: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    let dom = String::from_utf8_lossy(&o.stdout);
    let body = dom
        .split("<body")
        .nth(1)
        .and_then(|b| b.split('>').next())
        .unwrap_or_else(|| panic!("no <body> in the rendered DOM"));
    assert!(
        body.contains(&format!("data-images-loaded=\"{n}/{n}\"")),
        "not every figure decoded in the browser: <body{body}>"
    );
    assert!(
        !body.contains("data-error"),
        "the page reported an error: <body{body}>"
    );

    // Drawn: a screenshot that is not blank.
    let shot = dir.path().join("shot.png");
    let o = headless(
        browser,
        &[
            "--window-size=1280,2000",
            &format!("--screenshot={}", shot.display()),
            &url,
        ],
    );
    assert!(
        o.status.success(),
        "chromium failed: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    let decoder = png::Decoder::new(std::io::BufReader::new(std::fs::File::open(&shot).unwrap()));
    let mut reader = decoder.read_info().unwrap();
    let mut buf = vec![0; reader.output_buffer_size()];
    let info = reader.next_frame(&mut buf).unwrap();
    assert_eq!((info.width, info.height), (1280, 2000));
    let px = info.color_type.samples();
    let pixels: Vec<&[u8]> = buf[..info.buffer_size()].chunks(px).collect();
    let inked = pixels
        .iter()
        .filter(|p| p[..3].iter().any(|&c| c < 200))
        .count();
    let share = inked as f64 / pixels.len() as f64;
    assert!(
        share > 0.01 && share < 0.9,
        "the screenshot looks blank or solid: {:.1} % of pixels inked",
        100.0 * share
    );
}
