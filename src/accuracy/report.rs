//! The report's analysis (Pareto front, time to a target error) and its files:
//! accuracy.csv, accuracy.json, accuracy.md, the plots and the kept images,
//! staged in a hidden folder and moved into place only when all are written.
use super::{plot, AccuracyError, Point, Report};
use serde::Serialize;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// The targets of the time-to-target table: (metric, value).
pub const TARGETS: [(&str, f64); 5] = [
    ("hdr_flip", 0.10),
    ("hdr_flip", 0.05),
    ("hdr_flip", 0.03),
    ("rel_mse", 1e-2),
    ("rel_mse", 1e-3),
];

/// How long one curve takes to reach one target error.
#[derive(Clone, Debug, Serialize)]
pub struct TargetTime {
    /// The curve (a family read along spp or frames).
    pub family: String,
    /// "hdr_flip" or "rel_mse".
    pub metric: &'static str,
    /// The target error.
    pub target: f64,
    /// GPU ms, interpolated log-log between the two points that bracket the
    /// target; None when no point of the curve reaches it.
    pub ms: Option<f64>,
    /// The curve's first point already reaches the target (ms is that point's time).
    pub at_first_point: bool,
    /// The curve's lowest error and its time (its floor within the sweep).
    pub best: f64,
    /// The GPU ms of that lowest error.
    pub best_ms: f64,
}

/// Indices of the points (time, error) that no other point beats on both:
/// none has time ≤ and error ≤ with one of them strictly lower. Sorted by time.
pub fn pareto_front(points: &[(f64, f64)]) -> Vec<usize> {
    let mut order: Vec<usize> = (0..points.len())
        .filter(|&i| points[i].0.is_finite() && points[i].1.is_finite())
        .collect();
    // By time, then by error: a point is on the front when its error is below
    // that of every point before it.
    order.sort_by(|&a, &b| {
        points[a]
            .0
            .total_cmp(&points[b].0)
            .then(points[a].1.total_cmp(&points[b].1))
    });
    let mut front = Vec::new();
    let mut best = f64::INFINITY;
    for i in order {
        if points[i].1 < best {
            best = points[i].1;
            front.push(i);
        }
    }
    front
}

/// The time at which a curve of (time, error) points, in the order measured,
/// first reaches `target` (interpolated log-log), or None.
pub fn time_to_target(curve: &[(f64, f64)], target: f64) -> Option<(f64, bool)> {
    let i = curve.iter().position(|p| p.1 <= target)?;
    if i == 0 {
        return Some((curve[0].0, true));
    }
    let ((t0, e0), (t1, e1)) = (curve[i - 1], curve[i]);
    if !(t0 > 0.0 && t1 > 0.0 && e0 > 0.0 && e1 > 0.0) || e0 == e1 {
        return Some((t1, false));
    }
    let f = (target.ln() - e0.ln()) / (e1.ln() - e0.ln());
    Some(((t0.ln() + f * (t1.ln() - t0.ln())).exp(), false))
}

fn metric(p: &Point, name: &str) -> f64 {
    match name {
        "hdr_flip" => p.hdr_flip,
        _ => p.rel_mse,
    }
}

/// The families read along one progressive run (spp or frames), in order.
pub(super) fn curves(points: &[Point]) -> Vec<(String, Vec<&Point>)> {
    let mut out: Vec<(String, Vec<&Point>)> = Vec::new();
    for p in points
        .iter()
        .filter(|p| p.axis == "spp" || p.axis == "frames")
    {
        match out.iter_mut().find(|c| c.0 == p.family) {
            Some(c) => c.1.push(p),
            None => out.push((p.family.clone(), vec![p])),
        }
    }
    for c in &mut out {
        c.1.sort_by(|a, b| a.gpu_ms.total_cmp(&b.gpu_ms));
    }
    out
}

pub(super) fn targets(points: &[Point]) -> Vec<TargetTime> {
    let mut out = Vec::new();
    for (family, curve) in curves(points) {
        for (name, target) in TARGETS {
            let xy: Vec<(f64, f64)> = curve.iter().map(|p| (p.gpu_ms, metric(p, name))).collect();
            let best = curve
                .iter()
                .min_by(|a, b| metric(a, name).total_cmp(&metric(b, name)));
            let hit = time_to_target(&xy, target);
            out.push(TargetTime {
                family: family.clone(),
                metric: name,
                target,
                ms: hit.map(|h| h.0),
                at_first_point: hit.is_some_and(|h| h.1),
                best: best.map_or(f64::NAN, |b| metric(b, name)),
                best_ms: best.map_or(f64::NAN, |b| b.gpu_ms),
            });
        }
    }
    out
}

/// A short name of a point for plot labels and tables.
pub(super) fn label(p: &Point) -> String {
    match p.axis {
        "spp" => format!("{} spp", p.settings.spp),
        "frames" => format!("{} f{}", p.settings.denoiser, p.settings.frames),
        _ => format!("{} {}={}", p.settings.mode, p.axis, p.value),
    }
}

/// `x` with `digits` significant digits (what the Markdown tables print).
pub fn significant(x: f64, digits: usize) -> String {
    if !x.is_finite() {
        return format!("{x}");
    }
    if x == 0.0 {
        return "0".into();
    }
    let magnitude = x.abs().log10().floor() as i32;
    let decimals = (digits as i32 - 1 - magnitude).max(0) as usize;
    if !(-4..=6).contains(&magnitude) {
        return format!("{:.*e}", digits.saturating_sub(1), x);
    }
    format!("{x:.decimals$}")
}

const CSV_HEADER: &str = "id,family,axis,value,mode,width,height,spp,frames,max_bounces,rr_start,\
texture_prefilter,denoiser,taa,psr_hops,lobe_choice,sampler,rel_mse,psnr_db,hdr_flip,bias_percent,gpu_ms,\
unit_ms,wall_ms,dropped_samples,pareto,pareto_rel_mse,passes";

/// accuracy.csv: one row per point, every setting and metric (f64 printed
/// exactly: Rust's shortest representation that reads back to the same value).
pub fn csv(report: &Report) -> String {
    let mut s = String::from(CSV_HEADER);
    s.push('\n');
    for p in &report.points {
        let st = &p.settings;
        let passes: Vec<String> = p.passes.iter().map(|(n, ms)| format!("{n}:{ms}")).collect();
        let _ = writeln!(
            s,
            "{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{}",
            p.id,
            p.family,
            p.axis,
            p.value,
            st.mode,
            st.width,
            st.height,
            st.spp,
            st.frames,
            st.max_bounces,
            st.rr_start,
            st.texture_prefilter,
            st.denoiser,
            st.taa,
            st.psr_hops,
            st.lobe_choice,
            st.sampler,
            p.rel_mse,
            p.psnr_db,
            p.hdr_flip,
            p.bias_percent,
            p.gpu_ms,
            p.unit_ms,
            p.wall_ms,
            p.dropped_samples,
            p.pareto,
            p.pareto_rel_mse,
            passes.join(";")
        );
    }
    s
}

fn ms_text(ms: f64) -> String {
    if ms >= 1000.0 {
        format!("{} s", significant(ms / 1e3, 3))
    } else {
        format!("{} ms", significant(ms, 3))
    }
}

/// accuracy.md: what a person reads.
pub fn markdown(report: &Report) -> String {
    let r = report;
    let mut s = String::new();
    let _ = writeln!(s, "# What accuracy costs: {}\n", r.scene);
    let _ = writeln!(
        s,
        "- Device: {} ({}), {} backend\n- Image: {}x{}; scene hash {}, {} triangles\n\
         - Fixed settings off their axis: {} spp (reference mode), {} frames (real-time mode)\n\
         - Sweep wall time: {:.1} s",
        r.device,
        r.driver,
        r.backend,
        r.width,
        r.height,
        r.scene_hash,
        r.triangles,
        r.fixed_spp,
        r.fixed_frames,
        r.wall_s
    );
    let reference = match (r.reference.source, r.reference.spp) {
        ("file", _) => format!("the given file {}", r.reference.path.display()),
        (src, Some(spp)) => format!(
            "our own reference mode at {spp} spp ({}; {} {}; another seed than the points')",
            if r.reference.texture_prefilter {
                "textures prefiltered by the ray cone, as `--texture-prefilter on` asked"
            } else {
                "full-resolution textures: the pixel's true integral"
            },
            if src == "cached" {
                "cached from an earlier run in"
            } else {
                "rendered in this run, cached in"
            },
            r.reference.path.display()
        ),
        (_, None) => r.reference.path.display().to_string(),
    };
    let _ = writeln!(
        s,
        "- Reference: {reference}; mean luminance {}\n",
        significant(r.reference.mean_luminance, 5)
    );
    let _ = writeln!(
        s,
        "Times are GPU milliseconds from timestamps of everything that made a point's image: for \
         a progressive run (reference spp, real-time frames) all samples or frames up to it. \
         Real-time points compare the displayed frame's linear HDR (after TAA) with the reference. \
         Bias is the mean luminance against the reference's.\n"
    );
    let _ = writeln!(s, "## Time to a target error\n");
    let _ = write!(s, "| curve |");
    for (m, t) in TARGETS {
        let _ = write!(
            s,
            " {} {} |",
            if m == "hdr_flip" {
                "HDR-FLIP"
            } else {
                "relMSE"
            },
            t
        );
    }
    let _ = writeln!(s, "\n|---|{}", "---|".repeat(TARGETS.len()));
    let mut families: Vec<&str> = Vec::new();
    for t in &r.targets {
        if !families.contains(&t.family.as_str()) {
            families.push(&t.family);
        }
    }
    for f in families {
        let _ = write!(s, "| {f} |");
        for t in r.targets.iter().filter(|t| t.family == f) {
            let cell = match t.ms {
                Some(ms) if t.at_first_point => format!("≤ {} (first point)", ms_text(ms)),
                Some(ms) => ms_text(ms),
                None => format!(
                    "not reached (best {} at {})",
                    significant(t.best, 3),
                    ms_text(t.best_ms)
                ),
            };
            let _ = write!(s, " {cell} |");
        }
        s.push('\n');
    }
    let _ = writeln!(
        s,
        "\n## Pareto front (HDR-FLIP against GPU time)\n\nNo other point is both faster and more \
         accurate than these.\n\n| id | point | family | GPU ms | HDR-FLIP | relMSE |\n|---|---|---|---|---|---|"
    );
    for p in r.points.iter().filter(|p| p.pareto) {
        let _ = writeln!(
            s,
            "| {} | {} | {} | {} | {} | {} |",
            p.id,
            label(p),
            p.family,
            significant(p.gpu_ms, 4),
            significant(p.hdr_flip, 4),
            significant(p.rel_mse, 4)
        );
    }
    let _ = writeln!(
        s,
        "\n## Plots\n\n![HDR-FLIP against GPU time](error_vs_time.png)\n\n\
         ![relMSE against samples or frames](error_vs_samples.png)\n"
    );
    let _ = writeln!(
        s,
        "## All points\n\n| id | family | value | mode | size | spp | frames | denoiser | taa | psr | lobe | bounces | rr | prefilter | GPU ms | per unit ms | wall ms | relMSE | PSNR dB | HDR-FLIP | bias % | pareto |\n|{}",
        "---|".repeat(22)
    );
    for p in &r.points {
        let st = &p.settings;
        let _ = writeln!(
            s,
            "| {} | {} | {} | {} | {}x{} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} |",
            p.id,
            p.family,
            p.value,
            st.mode,
            st.width,
            st.height,
            st.spp,
            st.frames,
            st.denoiser,
            on_off(st.taa),
            st.psr_hops,
            on_off(st.lobe_choice),
            st.max_bounces,
            st.rr_start,
            on_off(st.texture_prefilter),
            significant(p.gpu_ms, 4),
            significant(p.unit_ms, 4),
            significant(p.wall_ms, 4),
            significant(p.rel_mse, 4),
            significant(p.psnr_db, 4),
            significant(p.hdr_flip, 4),
            significant(p.bias_percent, 3),
            if p.pareto { "yes" } else { "" }
        );
    }
    s
}

fn on_off(b: bool) -> &'static str {
    if b {
        "on"
    } else {
        "off"
    }
}

fn io(path: &Path) -> impl FnOnce(std::io::Error) -> AccuracyError + '_ {
    move |source| AccuracyError::Io {
        path: path.to_path_buf(),
        source,
    }
}

/// Writes the report into `dir` (created when missing): accuracy.csv, .json
/// and .md, error_vs_time.svg/.png, error_vs_samples.svg/.png and, for kept
/// images, images/point_NNN.exr. Everything is written into a hidden staging
/// folder first and moved into place at the end, so a failure leaves no
/// partial report. Returns the paths written.
pub fn write_report(report: &Report, dir: &Path) -> Result<Vec<PathBuf>, AccuracyError> {
    std::fs::create_dir_all(dir).map_err(io(dir))?;
    let stage = dir.join(format!(".accuracy-{}.partial", std::process::id()));
    let result = write_staged(report, &stage).and_then(|files| {
        let mut out = Vec::new();
        for rel in files {
            let to = dir.join(&rel);
            if let Some(parent) = to.parent() {
                std::fs::create_dir_all(parent).map_err(io(parent))?;
            }
            let from = stage.join(&rel);
            std::fs::rename(&from, &to).map_err(io(&to))?;
            out.push(to);
        }
        Ok(out)
    });
    let _ = std::fs::remove_dir_all(&stage);
    result
}

fn write_staged(report: &Report, stage: &Path) -> Result<Vec<PathBuf>, AccuracyError> {
    std::fs::create_dir_all(stage).map_err(io(stage))?;
    let mut files = Vec::new();
    let mut text = |name: &str, body: String| -> Result<(), AccuracyError> {
        let path = stage.join(name);
        std::fs::write(&path, body).map_err(io(&path))?;
        files.push(PathBuf::from(name));
        Ok(())
    };
    text("accuracy.csv", csv(report))?;
    text("accuracy.json", serde_json::to_string_pretty(report)?)?;
    text("accuracy.md", markdown(report))?;
    for name in plot::draw_all(report, stage)? {
        files.push(PathBuf::from(name));
    }
    let kept: Vec<&Point> = report.points.iter().filter(|p| p.image.is_some()).collect();
    if !kept.is_empty() {
        std::fs::create_dir_all(stage.join("images")).map_err(io(stage))?;
        for p in kept {
            if let Some(img) = &p.image {
                let rel = PathBuf::from(format!("images/point_{:03}.exr", p.id));
                crate::image_io::write_exr(&stage.join(&rel), img)?;
                files.push(rel);
            }
        }
    }
    Ok(files)
}
