//! Scratch experiment (not committed): flow fits on LASA shapes.
use learn::fit::{Family, FitSettings};
use learn::metrics::dtw_distance;
use learn::pipeline::learn_model;
use learn::training::DataOptions;
use std::time::Instant;

fn env<T: std::str::FromStr>(k: &str, d: T) -> T {
    std::env::var(k)
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(d)
}

fn cpu() -> f64 {
    let text = std::fs::read_to_string("/proc/thread-self/schedstat").unwrap();
    text.split_whitespace()
        .next()
        .unwrap()
        .parse::<f64>()
        .unwrap()
        * 1e-9
}

fn main() {
    let dir = std::path::PathBuf::from(std::env::var("LASA").unwrap());
    let filter: Vec<String> = std::env::args().skip(1).collect();
    let mut shapes: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| {
            p.extension().is_some_and(|e| e == "mat") && !p.to_string_lossy().contains("Multi")
        })
        .filter(|p| {
            filter.is_empty()
                || filter
                    .iter()
                    .any(|f| p.file_stem().unwrap().to_string_lossy() == *f)
        })
        .collect();
    shapes.sort();
    let mut s = FitSettings {
        family: if std::env::var("PAPER").is_ok() {
            Family::Network
        } else if std::env::var("FLOW").is_ok() {
            Family::Flow
        } else {
            Family::Auto
        },
        ..FitSettings::default()
    };
    s.flow.layers = env("L", s.flow.layers);
    s.flow.segments = env("M", s.flow.segments);
    s.flow.smoothing = env("BETA", s.flow.smoothing);
    s.flow.iterations = env("IT", s.flow.iterations);
    s.flow.gn_samples = env("GN", s.flow.gn_samples);
    s.flow.rate_floor = env("KF", s.flow.rate_floor);
    s.flow.radius = env("R", s.flow.radius);
    s.flow.shooting = env("SH", s.flow.shooting);
    s.flow.tolerance = env("TOL", s.flow.tolerance);
    s.flow.levels = env("LV", s.flow.levels);
    s.flow.shear = env("SHEAR", s.flow.shear);
    s.flow.clocks = env("CLOCKS", 1) == 1;
    s.flow.pace_penalty = env("PACEP", s.flow.pace_penalty);
    s.flow.starts = env("STARTS", s.flow.starts);
    s.flow.shift_penalty = env("SHP", s.flow.shift_penalty);
    s.flow.shooting_iterations = env("SHIT", s.flow.shooting_iterations);
    let (mut all, mut times) = (vec![], vec![]);
    let mut allstiff: Vec<f64> = vec![];
    let mut allttg: Vec<f64> = vec![];
    let mut allloo: Vec<f64> = vec![];
    if let Ok(f) = std::env::var("DEMOS") {
        shapes = vec![std::path::PathBuf::from(f)];
    }
    for path in &shapes {
        let name = path.file_stem().unwrap().to_string_lossy().into_owned();
        let set = if path.extension().is_some_and(|e| e == "mcap") {
            ingest::read_demonstrations(path).unwrap()
        } else {
            let rec = ingest::sources::open(path, &Default::default()).unwrap();
            let out = ingest::run_pipeline(&rec, &ingest::Settings::defaults_for(2)).unwrap();
            ingest::DemoSet {
                demos: out.demos,
                record: ingest::IngestRecord {
                    tool_version: String::new(),
                    sources: vec![],
                    joint: String::new(),
                    user: None,
                    frame_id: String::new(),
                    dim: 2,
                    settings: serde_json::Value::Null,
                    summary: serde_json::Value::Null,
                },
                file_sha256: None,
            }
        };
        let dim = set.demos[0].dim;
        let t = Instant::now();
        let c0 = cpu();
        let l = learn_model(&set, &DataOptions::default(), &s, &mut |_| {}).unwrap();
        let _wall = t.elapsed().as_secs_f64();
        let secs = cpu() - c0;
        let m = &l.model;
        if std::env::var("SLOPES").is_ok() {
            println!(
                "slopes {:?}",
                m.flow_bounds
                    .as_ref()
                    .unwrap()
                    .layer_slopes
                    .iter()
                    .map(|x| (x * 100.0).round() / 100.0)
                    .collect::<Vec<_>>()
            );
        }
        let mut d10 = 0.0;
        let mut d1 = 0.0;
        let mut ttg = vec![];
        let mut stiff: f64 = 0.0;
        for d in &set.demos {
            let p: Vec<Vec<f64>> = d
                .positions
                .iter()
                .map(|x| x.as_slice()[..dim].to_vec())
                .collect();
            let dt = d.mean_period_s();
            let r = learn::rollout::rk4(m, &p[0], dt, 10 * (p.len() - 1));
            {
                let mut worst: f64 = 0.0;
                let mut jac = vec![0.0; dim * dim];
                let mut at = 0;
                for (i, x) in r.iter().take(p.len()).enumerate() {
                    m.jacobian(x, m.goal(), &mut jac);
                    let v = jac.iter().map(|v| v * v).sum::<f64>().sqrt();
                    if v > worst {
                        worst = v;
                        at = i;
                    }
                }
                if std::env::var("STIFF").is_ok() {
                    println!("  stiff {:.2} at sample {at} of {}", worst * dt, p.len());
                }
                stiff = stiff.max(worst * dt);
            }
            let sub = |v: &[Vec<f64>]| v.iter().step_by(10).cloned().collect::<Vec<_>>();
            if r.len() < p.len() {
                println!("rollout blew up after {} steps", r.len());
                continue;
            }
            d10 += dtw_distance(&sub(&p), &sub(&r[..p.len()]));
            if let Ok(dir) = std::env::var("DUMP") {
                use std::io::Write;
                let mut f = std::fs::OpenOptions::new()
                    .create(true)
                    .append(true)
                    .open(format!("{dir}/{name}.csv"))
                    .unwrap();
                for (a, b) in p.iter().zip(&r) {
                    writeln!(f, "{},{},{},{}", a[0], a[1], b[0], b[1]).unwrap();
                }
                let _ = dim;
            }
            d1 += dtw_distance(&p, &r[..p.len()]);
            let g = m.goal();
            let dist = |x: &[f64]| {
                x.iter()
                    .zip(g)
                    .map(|(a, b)| (a - b).powi(2))
                    .sum::<f64>()
                    .sqrt()
            };
            let d0 = dist(&p[0]);
            let a = p.iter().position(|x| dist(x) <= 0.02 * d0);
            let b = r.iter().position(|x| dist(x) <= 0.02 * d0);
            if let (Some(a), Some(b)) = (a, b) {
                ttg.push(b as f64 / a as f64);
            } else {
                ttg.push(f64::NAN);
            }
        }
        d10 /= set.demos.len() as f64;
        d1 /= set.demos.len() as f64;
        let mut loo = f64::NAN;
        if std::env::var("LOO").is_ok() {
            let mut acc = 0.0;
            for k in 0..set.demos.len() {
                let opts = DataOptions {
                    demos: Some((0..set.demos.len()).filter(|&i| i != k).collect()),
                    goal: Some(m.goal().to_vec()),
                    ..DataOptions::default()
                };
                let lk = learn_model(&set, &opts, &s, &mut |_| {}).unwrap();
                let d = &set.demos[k];
                let p: Vec<Vec<f64>> = d
                    .positions
                    .iter()
                    .map(|x| x.as_slice()[..dim].to_vec())
                    .collect();
                let r = learn::rollout::rk4(&lk.model, &p[0], d.mean_period_s(), p.len() - 1);
                let sub = |v: &[Vec<f64>]| v.iter().step_by(10).cloned().collect::<Vec<_>>();
                acc += dtw_distance(&sub(&p), &sub(&r));
            }
            loo = acc / set.demos.len() as f64;
            allloo.push(loo);
        }
        allttg.extend(ttg.iter().cloned());
        ttg.sort_by(f64::total_cmp);
        if std::env::var("SPEED").is_ok() {
            let goal = m.goal().to_vec();
            let mut x = set.demos[0].positions[0].as_slice()[..dim].to_vec();
            let mut out = vec![0.0; dim];
            let count = 3_000_000;
            let t = cpu();
            for i in 0..count {
                m.velocity(&x, &goal, &mut out);
                x[i % dim] += 1e-12 * out[0];
            }
            let lat = count as f64 / (cpu() - t);
            let t = cpu();
            let mut acc = 0.0;
            for i in 0..count {
                x[0] = goal[0] + (i & 1023) as f64 * 1e-3;
                m.velocity(std::hint::black_box(&x), &goal, &mut out);
                acc += out[0];
            }
            let thr = count as f64 / (cpu() - t);
            std::hint::black_box(acc);
            println!(
                "  evals: chained {:.2} M/s, independent {:.2} M/s",
                lat / 1e6,
                thr / 1e6
            );
            for round in 0..4 {
                let flow = m.flow.as_ref().unwrap();
                let z: Vec<f64> = x
                    .iter()
                    .zip(&goal)
                    .map(|(a, b)| (a - b) / m.scale)
                    .collect();
                let mut zz = z.clone();
                let t = cpu();
                for i in 0..count {
                    flow.field(&m.net, &zz, &mut out);
                    zz[i % dim] = z[i % dim] + 1e-12 * out[0];
                }
                println!(
                    "  round {round} flow.field chained {:.2} M/s",
                    count as f64 / (cpu() - t) / 1e6
                );
            }
        }
        let cert = m.verify();
        if let Some(sel) = &m.fit.selection {
            print!(
                "[{}: {}] ",
                sel.chosen,
                sel.candidates
                    .iter()
                    .map(|c| format!("{}={:.3}", c.name, c.held_out_dtwd.unwrap_or(f64::NAN)))
                    .collect::<Vec<_>>()
                    .join(" ")
            );
        }
        allstiff.push(stiff);
        println!("{name:18} vrmse {:7.3} DTWD10 {d10:6.3} LOO {loo:6.3} DTWD1 {d1:6.3} stiff {stiff:7.2} ttg {:5.2} fit {secs:5.2}s obj {:.3e} it {} rate {:.3} cert {}", m.fit.vrmse, ttg[ttg.len()/2], m.fit.objective, m.fit.certified_steps, m.rate, cert.as_ref().map(|r| format!("ok cond {:.1e}", r.flow.as_ref().unwrap().metric_condition)).unwrap_or_else(|e| e.to_string()));
        all.push(d10);
        times.push(secs);
    }
    times.sort_by(f64::total_cmp);
    allstiff.sort_by(f64::total_cmp);
    allttg.sort_by(f64::total_cmp);
    if !allloo.is_empty() {
        println!(
            "LOO mean {:.3} max {:.3}",
            allloo.iter().sum::<f64>() / allloo.len() as f64,
            allloo.iter().cloned().fold(0.0, f64::max)
        );
    }
    println!(
        "ttg over all demos: median {:.2}, 10% {:.2}, 90% {:.2}",
        allttg[allttg.len() / 2],
        allttg[allttg.len() / 10],
        allttg[allttg.len() * 9 / 10]
    );
    println!(
        "mean DTWD10 {:.3} max {:.3} median fit {:.2} max {:.2} stiff median {:.2} max {:.2}",
        all.iter().sum::<f64>() / all.len() as f64,
        all.iter().cloned().fold(0.0, f64::max),
        times[times.len() / 2],
        times[times.len() - 1],
        allstiff[allstiff.len() / 2],
        allstiff[allstiff.len() - 1]
    );
}
