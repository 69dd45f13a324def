//! Random worlds (`planner gen-world`): objects of interest and obstacles placed at random, as a
//! scenario file. Obstacles may cover search cuboids on purpose: the planner must then report
//! those cuboids as unreachable with a reason instead of failing.

use std::fmt::Write;

use crate::bench::SplitMix64;
use crate::model::geometry::Aabb;

/// Size of the generated surveillance area [m].
pub const AREA: [f64; 3] = [500.0, 500.0, 150.0];

/// A scenario TOML with `objects` objects of interest and `obstacles` obstacles, from `seed`.
pub fn generate(seed: u64, objects: usize, obstacles: usize) -> String {
    generate_world(seed, objects, obstacles, false)
}

/// As [`generate`]; with `assessment`, also an `[assessment]` whose waypoints (one per object,
/// low, beside it) are placed where the straight line from the start crosses the most obstacles,
/// so that an obstacle-blind P1 would fly through them.
pub fn generate_world(seed: u64, objects: usize, obstacles: usize, assessment: bool) -> String {
    let mut rng = SplitMix64(seed.wrapping_mul(0x2545_F491_4F6C_DD1D) ^ 0x5eed);
    let faces_all = ["-x", "+x", "-y", "+y", "+z"];
    let mut placed: Vec<Aabb> = Vec::new(); // search regions of the objects placed so far
    let mut objs = Vec::new();
    for _ in 0..objects {
        for _attempt in 0..200 {
            let size = [rng.uniform(20.0, 50.0), rng.uniform(20.0, 50.0), rng.uniform(15.0, 50.0)];
            // One or two cells per face side: r(d) = 1.155 d between about half and all of the size.
            let distance = rng.uniform(0.45, 0.9) * size[0].max(size[1]);
            let reach = distance + 8.0;
            let min = [rng.uniform(reach, AREA[0] - reach - size[0]), rng.uniform(reach, AREA[1] - reach - size[1]), 0.0];
            let b = Aabb::new(min, [min[0] + size[0], min[1] + size[1], size[2]]);
            let region = b.inflated(reach);
            if b.max[2] + reach > AREA[2] || placed.iter().any(|p| p.intersects(&region)) {
                continue;
            }
            let mut faces: Vec<&str> = faces_all.iter().copied().filter(|_| rng.uniform(0.0, 1.0) < 0.5).collect();
            if faces.is_empty() {
                faces.push(faces_all[(rng.next_u64() % 4) as usize]);
            }
            placed.push(region);
            objs.push((b, distance, faces));
            break;
        }
    }
    let mut obs: Vec<Aabb> = Vec::new();
    let start;
    loop {
        let p = [rng.uniform(10.0, AREA[0] - 10.0), rng.uniform(10.0, AREA[1] - 10.0), rng.uniform(5.0, 20.0)];
        if !objs.iter().any(|(b, _, _)| b.inflated(5.0).contains(&p, 0.0)) {
            start = p;
            break;
        }
    }
    for _ in 0..obstacles {
        for _attempt in 0..200 {
            let size = [rng.uniform(8.0, 60.0), rng.uniform(8.0, 60.0), rng.uniform(10.0, 90.0)];
            let min = [rng.uniform(0.0, AREA[0] - size[0]), rng.uniform(0.0, AREA[1] - size[1]), 0.0];
            let b = Aabb::new(min, [min[0] + size[0], min[1] + size[1], size[2]]);
            // Keep the start free and obstacles off the objects themselves; cuboids may be hit.
            if b.inflated(5.0).contains(&start, 0.0) || objs.iter().any(|(o, _, _)| o.inflated(2.0).intersects(&b)) {
                continue;
            }
            obs.push(b);
            break;
        }
    }
    let mut s = String::new();
    let _ = writeln!(s, "# Random world: seed {seed}, {} objects, {} obstacles (planner gen-world).", objs.len(), obs.len());
    let _ = writeln!(s, "name = \"random-{seed}\"\n");
    let _ = writeln!(
        s,
        "[agent]\ndt = 1.0\nmass = 3.35\ndrag = 0.2\nu_max = 20.0\nv_max = 15.0\nstart = [{:.2}, {:.2}, {:.2}]\nsafety_margin = 1.0\n",
        start[0], start[1], start[2]
    );
    let _ = writeln!(s, "[camera]\nfov_deg = 60.0\n");
    let _ = writeln!(s, "[search]\nhorizon = 10\nweights = [0.3, 0.001, 1.5]\nmax_steps = 300\n");
    let _ = writeln!(s, "[bounds]\nmin = [0.0, 0.0, 0.0]\nmax = [{:.1}, {:.1}, {:.1}]\n", AREA[0], AREA[1], AREA[2]);
    for (b, d, faces) in &objs {
        let f: Vec<String> = faces.iter().map(|f| format!("\"{f}\"")).collect();
        let _ = writeln!(
            s,
            "[[object]]\nmin = [{:.2}, {:.2}, {:.2}]\nmax = [{:.2}, {:.2}, {:.2}]\ndistance = {:.2}\nfaces = [{}]\n",
            b.min[0],
            b.min[1],
            b.min[2],
            b.max[0],
            b.max[1],
            b.max[2],
            d,
            f.join(", ")
        );
    }
    for b in &obs {
        let _ = writeln!(
            s,
            "[[obstacle]]\nmin = [{:.2}, {:.2}, {:.2}]\nmax = [{:.2}, {:.2}, {:.2}]\n",
            b.min[0], b.min[1], b.min[2], b.max[0], b.max[1], b.max[2]
        );
    }
    if assessment && !objs.is_empty() {
        let boxes: Vec<Aabb> = objs.iter().map(|(b, _, _)| *b).chain(obs.iter().copied()).collect();
        let mut waypoints = Vec::new();
        let mut tour = 0.0;
        let mut from = start;
        for (b, d, _) in &objs {
            let c = b.centre();
            // Beside each side of the object, half way out to its search distance, 15 m up.
            let candidates =
                [[b.min[0] - 0.5 * d, c[1]], [b.max[0] + 0.5 * d, c[1]], [c[0], b.min[1] - 0.5 * d], [c[0], b.max[1] + 0.5 * d]]
                    .map(|[x, y]| [x, y, 15.0]);
            let free = |p: &[f64; 3]| {
                (0..2).all(|k| p[k] > 5.0 && p[k] < AREA[k] - 5.0) && !boxes.iter().any(|o| o.inflated(3.0).contains(p, 0.0))
            };
            let crossings = |p: &[f64; 3]| obs.iter().filter(|o| o.segment_intersects(&start, p)).count();
            let best = candidates.iter().filter(|p| free(p)).max_by_key(|p| crossings(p));
            if let Some(p) = best {
                tour += crate::model::geometry::dist(&from, p);
                from = *p;
                waypoints.push(*p);
            }
        }
        if !waypoints.is_empty() {
            let list: Vec<String> = waypoints.iter().map(|p| format!("[{:.2}, {:.2}, {:.2}]", p[0], p[1], p[2])).collect();
            // About 10 m/s along the straight tour, with room for detours round obstacles.
            let horizon = ((tour / 10.0).ceil() as usize + 15).clamp(20, 80);
            let _ = writeln!(
                s,
                "[assessment]\nhorizon = {horizon}\ntime_limit_s = 20.0\nmip_rel_gap = 0.01\nwaypoints = [{}]\n",
                list.join(", ")
            );
        }
    }
    s
}

/// `planner gen-world --seed N --objects K --obstacles M [--out FILE]`.
pub fn cli(args: &[String]) -> std::process::ExitCode {
    let usage = "usage: planner gen-world --seed N --objects K --obstacles M [--assessment] [--out FILE]";
    let (mut seed, mut objects, mut obstacles, mut out) = (None, 1usize, 0usize, None::<std::path::PathBuf>);
    let mut assessment = false;
    let mut it = args.iter();
    while let Some(a) = it.next() {
        if a == "--assessment" {
            assessment = true;
            continue;
        }
        let v = it.next();
        match (a.as_str(), v.map(|v| v.parse::<u64>())) {
            ("--seed", Some(Ok(n))) => seed = Some(n),
            ("--objects", Some(Ok(n))) if (n as usize) <= crate::scenario::MAX_OBJECTS => objects = n as usize,
            ("--obstacles", Some(Ok(n))) if (n as usize) <= crate::scenario::MAX_OBSTACLES => obstacles = n as usize,
            ("--out", Some(_)) => out = v.map(Into::into),
            _ => {
                eprintln!("error: gen-world: bad or incomplete flag {a} {}\n{usage}", v.map_or("", |v| v.as_str()));
                return std::process::ExitCode::from(2);
            }
        }
    }
    let Some(seed) = seed else {
        eprintln!("error: gen-world: --seed is required\n{usage}");
        return std::process::ExitCode::from(2);
    };
    let text = generate_world(seed, objects, obstacles, assessment);
    match out {
        Some(path) => {
            if let Err(e) = crate::bench::write_file(&path, &text) {
                eprintln!("error: {}: cannot write: {e}", path.display());
                return std::process::ExitCode::FAILURE;
            }
            eprintln!("[out] {}", path.display());
        }
        None => print!("{text}"),
    }
    std::process::ExitCode::SUCCESS
}
