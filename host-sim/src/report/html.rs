//! The report written out: every figure rendered, `index.html` with the claims table, and `claims.json`.

use super::Report;
use crate::output::figure::{self, Figure};
use anyhow::{Context, Result};
use base64::Engine;
use rayon::prelude::*;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

pub(super) fn esc(s: &str) -> String {
    s.replace('&', "&amp;").replace('<', "&lt;").replace('>', "&gt;")
}

const STYLE: &str = "body{font-family:sans-serif;max-width:1100px;margin:2em auto;padding:0 1em;color:#222}\
table{border-collapse:collapse;margin:1em 0;font-size:14px}td,th{border:1px solid #ccc;padding:4px 8px;text-align:left}\
.pass{color:#1a7f37;font-weight:bold}.fail{color:#c62828;font-weight:bold}figure{margin:1.5em 0}\
figure img{max-width:100%;border:1px solid #eee}figcaption{font-size:14px;color:#444}\
.strip{display:flex;flex-wrap:wrap;gap:8px}.strip figure{width:calc(50% - 4px);margin:0}.strip figcaption{font-size:15px}";

/// Renders every figure into `dir/figures/` and writes `dir/index.html`, `dir/claims.json` and the
/// animations beside them; returns index.html, claims.json, the figures' folder, then the animations.
pub fn write(report: &Report, dir: &Path, wall_s: f64) -> Result<Vec<PathBuf>> {
    let fig_dir = dir.join("figures");
    let figs: Vec<&Figure> = report.figures().collect();
    let rendered: Vec<[PathBuf; 2]> = figs.par_iter().map(|f| figure::render(f, &fig_dir)).collect::<Result<_>>()?;
    let mut html = String::new();
    let mut written = Vec::new();
    let passed = report.claims.iter().filter(|c| c.holds).count();
    let _ = write!(
        html,
        "<!doctype html><html><head><meta charset=\"utf-8\"><title>tacit report</title><style>{STYLE}</style></head><body>\
         <h1>tacit: the thesis's figures, regenerated</h1>\
         <p>Written by <code>tacit report</code> ({} grids) in {wall_s:.0} s. Every run is in-process and deterministic; \
         the figures are beside this page in <code>figures/</code> as PNG and SVG.</p>\
         {}<h2>Claims</h2><p>{passed} of {} claims hold.</p>\
         <table><tr><th>scenario</th><th>claim</th><th>figure</th><th>measured</th><th></th></tr>",
        report.grids_name,
        animations(report, dir, &mut written)?,
        report.claims.len()
    );
    for c in &report.claims {
        let _ = write!(
            html,
            "<tr><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td class=\"{}\">{}</td></tr>",
            esc(&c.scenario),
            esc(&c.claim),
            esc(&c.figure),
            esc(&c.measured),
            if c.holds { "pass" } else { "fail" },
            if c.holds { "pass" } else { "FAIL" }
        );
    }
    html.push_str("</table>");
    let mut k = 0;
    for s in &report.sections {
        let _ = write!(html, "<h2>{}</h2><p>{}</p>", esc(&s.title), s.prose);
        if s.strip {
            html.push_str("<div class=\"strip\">");
        }
        for f in &s.figures {
            let [png, svg] = &rendered[k];
            k += 1;
            let bytes = std::fs::read(png).with_context(|| format!("cannot read {}", png.display()))?;
            let b64 = base64::engine::general_purpose::STANDARD.encode(bytes);
            let name = |p: &Path| p.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
            let _ = write!(
                html,
                "<figure id=\"{}\"><img alt=\"{}\" src=\"data:image/png;base64,{b64}\"><figcaption>{} \
                 <a href=\"figures/{}\">PNG</a> · <a href=\"figures/{}\">SVG</a></figcaption></figure>",
                esc(&f.slug),
                esc(&f.title()),
                esc(&f.title()),
                name(png),
                name(svg)
            );
        }
        if s.strip {
            html.push_str("</div>");
        }
    }
    html.push_str("</body></html>\n");
    let index = dir.join("index.html");
    std::fs::write(&index, html).with_context(|| format!("cannot write {}", index.display()))?;
    let cj = dir.join("claims.json");
    std::fs::write(&cj, serde_json::to_string_pretty(&report.claims)?)?;
    Ok([index, cj, fig_dir].into_iter().chain(written).collect())
}

/// Writes each of the report's animations beside index.html (`animation-<slug>.html` and `.gif`, noted
/// in `written`) and returns the page's section showing them: the GIF, linked to its player.
fn animations(report: &Report, dir: &Path, written: &mut Vec<PathBuf>) -> Result<String> {
    let mut html = String::new();
    if report.animations.is_empty() {
        return Ok(html);
    }
    html.push_str("<h2>The formation in motion</h2>");
    for (slug, caption, scene) in &report.animations {
        let stem = format!("animation-{slug}");
        let files = crate::output::animation::write_as(scene, dir, &stem)?;
        let path = files.get(1).with_context(|| format!("{stem}.gif was not drawn"))?;
        let gif = std::fs::read(path).with_context(|| format!("cannot read {}", path.display()))?;
        let b64 = base64::engine::general_purpose::STANDARD.encode(gif);
        let _ = write!(
            html,
            "<figure id=\"{stem}\"><a href=\"{stem}.html\"><img alt=\"{}\" src=\"data:image/gif;base64,{b64}\"></a>\
             <figcaption>{} <a href=\"{stem}.html\">Open the player</a> (scrub, play, pause, speed; one file beside \
             this page, no server) · <a href=\"{stem}.gif\">GIF</a></figcaption></figure>",
            esc(caption),
            esc(caption)
        );
        written.extend(files);
    }
    Ok(html)
}
