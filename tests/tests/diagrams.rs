//! The guide's geometry diagrams (`book/src/images/scenario-{a,b}.svg`) are what their script,
//! `tools/diagrams/draw.py`, writes: a change to either without the other fails here.

use std::path::Path;
use std::process::Command;

#[test]
fn the_committed_diagrams_are_what_the_script_draws() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).parent().unwrap();
    let out = std::env::temp_dir().join(format!("tacit-diagrams-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&out);
    let status = Command::new("python3")
        .arg(root.join("tools/diagrams/draw.py"))
        .arg("--out")
        .arg(&out)
        .stdout(std::process::Stdio::null())
        .status()
        .expect("python3 runs tools/diagrams/draw.py");
    assert!(status.success(), "tools/diagrams/draw.py failed: {status}");
    for name in ["scenario-a.svg", "scenario-b.svg"] {
        let drawn = std::fs::read_to_string(out.join(name)).unwrap();
        let committed = std::fs::read_to_string(root.join("book/src/images").join(name)).unwrap();
        assert!(drawn.starts_with("<svg") && drawn.contains("</svg>"), "{name} is not an SVG document");
        assert_eq!(
            committed, drawn,
            "book/src/images/{name} differs from what tools/diagrams/draw.py writes; run `python3 tools/diagrams/draw.py`"
        );
    }
    std::fs::remove_dir_all(&out).unwrap();
}
