//! The funnel angle-of-repose measurement of the LIGGGHTS cross-code check (issue #28,
//! `dem_integrator::aor`): its readers point at the file, line and column of what they cannot
//! read; it finds the angle of a cone of spheres of known angle; and it reads the deck's own
//! `results.json`. (The agreement with `measure_aor.py` itself, to 1e-9, is a unit test of the
//! module.) Cheap: no simulation.

use dem_integrator::aor::{
    self, AorError, AorSettings, CaseSummary, PileFigures, Tolerances, parse_engine_csv,
    parse_positions, read_spheres,
};
use dem_verification::data_path;
use nalgebra::Vector3;
use rand::{Rng, SeedableRng};

/// The position of a parse error, or a description of what came instead.
fn at(
    result: Result<Vec<aor::SphereAt>, AorError>,
) -> Result<(String, usize, usize, String), String> {
    match result {
        Err(AorError::Parse { path, line, column, message }) => Ok((path, line, column, message)),
        other => Err(format!("expected a parse error, got {other:?}")),
    }
}

#[test]
fn engine_csv_errors_name_the_line_column_and_field() -> Result<(), String> {
    let good = "x,y,z,r,vx,vy,vz,body,type\n0.01,0.02,0.0025,0.0025,0,0,0,1,0\n";
    let spheres = parse_engine_csv(good, "final.csv").map_err(|e| e.to_string())?;
    assert_eq!(spheres, vec![(Vector3::new(0.01, 0.02, 0.0025), 0.0025)]);
    // Columns are found by name, in any order.
    let swapped = parse_engine_csv("r,z,y,x\n0.002,0.003,0.004,0.005\n", "f.csv")
        .map_err(|e| e.to_string())?;
    assert_eq!(swapped, vec![(Vector3::new(0.005, 0.004, 0.003), 0.002)]);

    let (path, line, column, message) = at(parse_engine_csv("x,y,radius\n1,2,3\n", "a.csv"))?;
    assert_eq!((path.as_str(), line, column), ("a.csv", 1, 1));
    assert!(message.contains("no column `z`"), "{message}");

    let bad_z = "x,y,z,r\n0.01,0.02,0.0025,0.0025\n0.01,0.02,zz,0.0025\n";
    let (_, line, column, message) = at(parse_engine_csv(bad_z, "b.csv"))?;
    assert_eq!((line, column), (3, 11), "{message}");
    assert!(message.contains("field `z`") && message.contains("`zz`"), "{message}");

    let short = "x,y,z,r\n0.01,0.02,0.0025\n";
    let (_, line, column, message) = at(parse_engine_csv(short, "c.csv"))?;
    assert_eq!((line, column), (2, 17), "{message}");
    assert!(message.contains("field `r`") && message.contains("missing"), "{message}");

    let negative = "x,y,z,r\n0.01,0.02,0.0025,-0.0025\n";
    let (_, line, column, message) = at(parse_engine_csv(negative, "d.csv"))?;
    assert_eq!((line, column), (2, 18), "{message}");
    assert!(message.contains("positive radius"), "{message}");

    let nan = "x,y,z,r\n NaN ,0.02,0.0025,0.0025\n";
    let (_, line, column, message) = at(parse_engine_csv(nan, "e.csv"))?;
    assert_eq!((line, column), (2, 2), "{message}");
    assert!(message.contains("not finite"), "{message}");
    Ok(())
}

const DUMP: &str = "ITEM: TIMESTEP\n350000\nITEM: NUMBER OF ATOMS\n2\nITEM: BOX BOUNDS ff ff ff\n\
-0.08 0.08\n-0.08 0.08\n-0.02 0.24\nITEM: ATOMS id type x y z radius\n\
1 1 0.01 0.02 0.0025 0.0025\n2 1 -0.01 0.0 0.0075 0.0025\n";

#[test]
fn liggghts_dump_and_table_errors_name_the_line_column_and_field() -> Result<(), String> {
    let spheres = parse_positions(DUMP, "final.txt").map_err(|e| e.to_string())?;
    assert_eq!(spheres.len(), 2);
    assert_eq!(spheres[1], (Vector3::new(-0.01, 0.0, 0.0075), 0.0025));
    // A second snapshot is not read (the script would choke on its ITEM lines).
    let two = format!("{DUMP}ITEM: TIMESTEP\n360000\n");
    assert_eq!(parse_positions(&two, "snap.txt").map_err(|e| e.to_string())?.len(), 2);

    let no_radius = DUMP.replace("x y z radius", "x y z diameter");
    let (path, line, column, message) = at(parse_positions(&no_radius, "final.txt"))?;
    assert_eq!((path.as_str(), line, column), ("final.txt", 9, 1));
    assert!(message.contains("no column `radius`"), "{message}");

    let bad = DUMP.replace("-0.01 0.0 0.0075", "-0.01 0.0 7.5e-3x");
    let (_, line, column, message) = at(parse_positions(&bad, "final.txt"))?;
    assert_eq!((line, column), (11, 15), "{message}");
    assert!(message.contains("field `z`") && message.contains("7.5e-3x"), "{message}");

    let ragged = DUMP.replace("2 1 -0.01 0.0 0.0075 0.0025", "2 1 -0.01 0.0 0.0075");
    let (_, line, _, message) = at(parse_positions(&ragged, "final.txt"))?;
    assert_eq!(line, 11, "{message}");
    assert!(message.contains("5 fields") && message.contains("names 6"), "{message}");

    let truncated = DUMP.replace("NUMBER OF ATOMS\n2", "NUMBER OF ATOMS\n3");
    let (_, _, _, message) = at(parse_positions(&truncated, "final.txt"))?;
    assert!(message.contains("2 rows") && message.contains("says 3"), "{message}");

    let table = "# x y z radius\n0.01 0.02 0.0025 0.0025\n\n0.01 0.02 0.0025 oops\n";
    let (_, line, column, message) = at(parse_positions(table, "plain.txt"))?;
    assert_eq!((line, column), (4, 18), "{message}");
    assert!(message.contains("field `radius`"), "{message}");

    let missing = std::path::Path::new("/nonexistent/final.txt");
    match read_spheres(missing) {
        Err(AorError::Io { path, .. }) => assert_eq!(path, "/nonexistent/final.txt"),
        other => return Err(format!("expected an I/O error, got {other:?}")),
    }
    Ok(())
}

/// The least-squares slope's largest change when each of the fitted values moves by at most
/// `delta`: `delta Σ|x − x̄| / Σ(x − x̄)²` over the fitted positions.
fn slope_bound(xs: &[f64], delta: f64) -> f64 {
    let mean = xs.iter().sum::<f64>() / xs.len() as f64;
    let abs: f64 = xs.iter().map(|x| (x - mean).abs()).sum();
    let squares: f64 = xs.iter().map(|x| (x - mean) * (x - mean)).sum();
    delta * abs / squares
}

#[test]
fn a_cone_of_spheres_measures_its_own_angle() -> Result<(), AorError> {
    let settings = AorSettings::default();
    for angle_deg in [25.0f64, 32.0, 40.0] {
        let cone = aor::synthetic_cone(angle_deg.to_radians(), 0.058, 0.0025);
        let m = aor::measure(&cone, &settings)?;
        // Every bin's highest top, radially and in each of the 8 flanks, is a ring sphere on the
        // bin's axis with its top exactly on the cone (see `synthetic_cone`): the envelope is a
        // line of slope tan(angle), and only round-off (~1e-13 °) is left.
        assert!((m.radial_angle_deg.unwrap_or(f64::NAN) - angle_deg).abs() < 1e-9, "{m:?}");
        assert_eq!(m.flanks.len(), 8);
        for f in &m.flanks {
            assert!((f.angle_deg.unwrap_or(f64::NAN) - angle_deg).abs() < 1e-9, "{f:?}");
            assert!(f.bins >= 5, "{f:?}");
        }
        assert!((m.flank_mean_deg.unwrap_or(f64::NAN) - angle_deg).abs() < 1e-9);
        assert_eq!(m.n_on_plate, cone.len());

        // Now every sphere moved up or down by up to delta = R/10 at random. Bins keep their
        // spheres (only z moved), and each bin's highest top moves by at most delta (a maximum
        // is 1-Lipschitz), so each fit's slope differs from tan(angle) by at most
        // slope_bound(fitted positions, delta), and the angle by no more (atan is 1-Lipschitz).
        let delta = 0.00025;
        let mut rng = rand_pcg::Pcg64::seed_from_u64(28);
        let rough: Vec<aor::SphereAt> = cone
            .iter()
            .map(|&(c, r)| (c + Vector3::new(0.0, 0.0, rng.random_range(-delta..delta)), r))
            .collect();
        let m = aor::measure(&rough, &settings)?;
        let (lo, hi) = (settings.band.0 * m.pile_height, settings.band.1 * m.pile_height);
        let fitted: Vec<f64> =
            m.radial_profile.iter().filter(|p| p.1 >= lo && p.1 <= hi).map(|p| p.0).collect();
        let bound = slope_bound(&fitted, delta).to_degrees();
        let radial = m.radial_angle_deg.unwrap_or(f64::NAN);
        assert!((radial - angle_deg).abs() <= bound, "{angle_deg}: {radial} beyond ±{bound}");
        // The flanks' bins are as many and as wide (one diameter from the axis outwards), so
        // the same bound holds for those with as many bins or more.
        for f in m.flanks.iter().filter(|f| f.bins >= fitted.len()) {
            let a = f.angle_deg.unwrap_or(f64::NAN);
            assert!((a - angle_deg).abs() <= bound, "{angle_deg}: {f:?} beyond ±{bound}");
        }
        assert!(bound < 2.0, "the test should be tight: ±{bound}°");
    }
    Ok(())
}

#[test]
fn the_decks_recorded_runs_are_read_and_compared() -> Result<(), Box<dyn std::error::Error>> {
    let path = data_path("liggghts-aor/deck/results.json");
    let text = std::fs::read_to_string(&path)?;
    let runs = aor::reference_runs(&text, "results.json", "plate_mur", "A")?;
    let seeds: Vec<u64> = runs.iter().map(|r| r.seed).collect();
    assert_eq!(seeds, aor::LIGGGHTS_SEEDS);
    let n: Vec<usize> = runs.iter().map(|r| r.figures.n_on_plate).collect();
    assert_eq!(n, [1464, 1504]);
    let figures: Vec<PileFigures> = runs.iter().map(|r| r.figures).collect();
    let reference = CaseSummary::of(&figures).ok_or("no summary")?;
    assert_eq!(reference.n_on_plate.mean, 1484.0);
    // A pile 4 % short, 9 % low and 3.9° flatter passes; one more of any fails.
    let flanks = reference.flank_mean_deg.ok_or("no flank mean")?.mean;
    let verdict = |n: f64, h: f64, a: f64| {
        let ours = PileFigures {
            n_on_plate: (1484.0 * n).round() as usize,
            pile_height: reference.pile_height.mean * h,
            flank_mean_deg: Some(flanks + a),
            flank_sd_deg: None,
            radial_angle_deg: None,
            base_radius: 0.06,
        };
        CaseSummary::of(&[ours]).map(|o| aor::compare(&o, &reference, &Tolerances::default()))
    };
    assert!(verdict(0.96, 0.91, -3.9).is_some_and(|c| c.pass));
    assert!(verdict(0.94, 1.0, 0.0).is_some_and(|c| !c.pass && !c.n_on_plate_pass));
    assert!(verdict(1.0, 1.11, 0.0).is_some_and(|c| !c.pass && !c.pile_height_pass));
    assert!(verdict(1.0, 1.0, 4.1).is_some_and(|c| !c.pass && !c.flank_mean_pass));
    let none = aor::reference_runs("{\"cases\": {}", "broken.json", "plate_mur", "A");
    assert!(matches!(none, Err(AorError::Parse { line: 1, .. })), "{none:?}");
    Ok(())
}
