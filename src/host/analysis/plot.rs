//! A readable SVG of the feasible sets of `fig:feasInputs` (no plotting dependency: the
//! figure is a handful of polygons, axes and labels).

use std::fmt::Write as _;

use super::feasible_set::FeasibleSets;

const WIDTH: f64 = 900.0;
const HEIGHT: f64 = 560.0;
const LEFT: f64 = 80.0;
const RIGHT: f64 = 250.0;
const TOP: f64 = 50.0;
const BOTTOM: f64 = 70.0;

/// Round-number tick step for a span.
pub(crate) fn tick_step(span: f64) -> f64 {
    let raw = span / 6.0;
    let mag = 10f64.powf(raw.log10().floor());
    let norm = raw / mag;
    let nice = if norm < 1.5 {
        1.0
    } else if norm < 3.5 {
        2.0
    } else if norm < 7.5 {
        5.0
    } else {
        10.0
    };
    nice * mag
}

/// The SVG document: `τ_z` horizontal, `f_Σ` vertical, sets A, B, C filled, hover dashed.
pub fn feasible_sets_svg(sets: &FeasibleSets, title: &str) -> String {
    let all = sets
        .a_thrust_range
        .iter()
        .chain(&sets.b_conventional)
        .chain(&sets.c_hinged);
    let (mut fmin, mut fmax, mut tmin, mut tmax) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
    for v in all {
        fmin = fmin.min(v[0]);
        fmax = fmax.max(v[0]);
        tmin = tmin.min(v[1]);
        tmax = tmax.max(v[1]);
    }
    if fmin > fmax {
        (fmin, fmax, tmin, tmax) = (0.0, 1.0, -1.0, 1.0);
    }
    let pad_t = 0.05 * (tmax - tmin).max(1e-9);
    let pad_f = 0.05 * (fmax - fmin).max(1e-9);
    let (tmin, tmax, fmin, fmax) = (tmin - pad_t, tmax + pad_t, fmin - pad_f, fmax + pad_f);
    let pw = WIDTH - LEFT - RIGHT;
    let ph = HEIGHT - TOP - BOTTOM;
    let x = |t: f64| LEFT + (t - tmin) / (tmax - tmin) * pw;
    let y = |f: f64| TOP + (fmax - f) / (fmax - fmin) * ph;
    let mut s = String::new();
    let _ = writeln!(
        s,
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{WIDTH}" height="{HEIGHT}" viewBox="0 0 {WIDTH} {HEIGHT}" font-family="sans-serif" font-size="13">"#
    );
    let _ = writeln!(s, r#"<rect width="100%" height="100%" fill="white"/>"#);
    let _ = writeln!(
        s,
        r#"<text x="{}" y="28" font-size="15" text-anchor="middle">{}</text>"#,
        WIDTH / 2.0,
        xml_escape(title)
    );
    // Grid and ticks.
    let ts = tick_step(tmax - tmin);
    let mut t = (tmin / ts).ceil() * ts;
    while t <= tmax {
        let _ = writeln!(
            s,
            r##"<line x1="{0:.1}" y1="{1}" x2="{0:.1}" y2="{2}" stroke="#ddd"/><text x="{0:.1}" y="{3}" text-anchor="middle">{4}</text>"##,
            x(t),
            TOP,
            TOP + ph,
            TOP + ph + 18.0,
            fmt_tick(t, ts)
        );
        t += ts;
    }
    let fs = tick_step(fmax - fmin);
    let mut f = (fmin / fs).ceil() * fs;
    while f <= fmax {
        let _ = writeln!(
            s,
            r##"<line x1="{1}" y1="{0:.1}" x2="{2}" y2="{0:.1}" stroke="#ddd"/><text x="{3}" y="{4:.1}" text-anchor="end">{5}</text>"##,
            y(f),
            LEFT,
            LEFT + pw,
            LEFT - 6.0,
            y(f) + 4.0,
            fmt_tick(f, fs)
        );
        f += fs;
    }
    let sets_drawn = [
        (
            &sets.a_thrust_range,
            "#4c72b0",
            "A: thrusts in [f_min, f_max]",
        ),
        (
            &sets.b_conventional,
            "#dd8452",
            "B: conventional, [0, f_max]",
        ),
        (&sets.c_hinged, "#55a868", "C: B + folding bounds"),
    ];
    for (poly, color, _) in &sets_drawn {
        if poly.is_empty() {
            continue;
        }
        let pts: Vec<String> = poly
            .iter()
            .map(|v| format!("{:.2},{:.2}", x(v[1]), y(v[0])))
            .collect();
        let _ = writeln!(
            s,
            r#"<polygon points="{}" fill="{color}" fill-opacity="0.55" stroke="{color}" stroke-width="1.5"/>"#,
            pts.join(" ")
        );
    }
    let hy = y(sets.hover_thrust);
    let _ = writeln!(
        s,
        r#"<line x1="{LEFT}" y1="{hy:.1}" x2="{}" y2="{hy:.1}" stroke="black" stroke-dasharray="5,4"/>"#,
        LEFT + pw
    );
    let _ = writeln!(
        s,
        r#"<rect x="{LEFT}" y="{TOP}" width="{pw}" height="{ph}" fill="none" stroke="black"/>"#
    );
    let _ = writeln!(
        s,
        r#"<text x="{}" y="{}" text-anchor="middle">yaw torque τ_z [N m]</text>"#,
        LEFT + pw / 2.0,
        HEIGHT - 25.0
    );
    let _ = writeln!(
        s,
        r#"<text x="22" y="{0}" text-anchor="middle" transform="rotate(-90 22 {0})">total thrust f_Σ [N]</text>"#,
        TOP + ph / 2.0
    );
    // Legend.
    let lx = LEFT + pw + 15.0;
    for (k, (_, color, label)) in sets_drawn.iter().enumerate() {
        let ly = TOP + 10.0 + 24.0 * k as f64;
        let _ = writeln!(
            s,
            r#"<rect x="{lx}" y="{ly}" width="14" height="14" fill="{color}" fill-opacity="0.55" stroke="{color}"/><text x="{}" y="{}">{}</text>"#,
            lx + 20.0,
            ly + 12.0,
            xml_escape(label)
        );
    }
    let ly = TOP + 10.0 + 24.0 * 3.0 + 7.0;
    let _ = writeln!(
        s,
        r#"<line x1="{lx}" y1="{ly}" x2="{}" y2="{ly}" stroke="black" stroke-dasharray="5,4"/><text x="{}" y="{}">hover, m g = {:.2} N</text>"#,
        lx + 14.0,
        lx + 20.0,
        ly + 4.0,
        sets.hover_thrust
    );
    s.push_str("</svg>\n");
    s
}

fn fmt_tick(v: f64, step: f64) -> String {
    let decimals = (-step.log10().floor()).max(0.0) as usize;
    let v = if v.abs() < step * 1e-9 { 0.0 } else { v };
    format!("{v:.decimals$}")
}

fn xml_escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
}
