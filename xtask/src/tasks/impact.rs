//! `cargo xtask impact` (issue #3): simulate one two-body impact with a contact law.
//!
//! Two equal spheres approach each other, each at `--speed`, or one sphere hits a fixed rigid
//! plane (`--wall`). `--angle-deg` is the incidence angle from the surface normal (0 = head-on),
//! `--spin` the initial spin about the axis normal to the plane of incidence (a partner sphere
//! gets the same spin). All physics is in `dem_contact::impact`; this task parses, dispatches and
//! prints.

use anyhow::Context;
use dem_contact::impact::{ImpactReport, ImpactSetup, PartnerSetup, simulate_impact};
use dem_contact::{
    CohesionSpec, ContactLaw, LawSpec, LawVisitor, Material, PairCoefficients, RollingSpec,
};

/// Command-line arguments.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// Normal law: hscm, hertz-mindlin or hooke.
    #[arg(long)]
    law: String,
    /// Rolling resistance model: cdt, epsd or epsd2 (default none).
    #[arg(long)]
    rolling: Option<String>,
    /// Linear cohesion energy density K (J/m³); turns linear cohesion on.
    #[arg(long, value_name = "K", allow_negative_numbers = true)]
    cohesion: Option<f64>,
    /// Radius of the (first) sphere (m).
    #[arg(long, allow_negative_numbers = true)]
    radius: f64,
    /// Radius of the second sphere (m); default: equal to --radius.
    #[arg(long, conflicts_with = "wall", allow_negative_numbers = true)]
    radius2: Option<f64>,
    /// Impact on a fixed rigid plane instead of a second sphere.
    #[arg(long)]
    wall: bool,
    /// Density (kg/m³).
    #[arg(long, allow_negative_numbers = true)]
    density: f64,
    /// Young's modulus (Pa).
    #[arg(long, allow_negative_numbers = true)]
    youngs: f64,
    /// Poisson's ratio.
    #[arg(long, allow_negative_numbers = true)]
    poisson: f64,
    /// Yield strength for HSCM (Pa); default estimate 0.003 E.
    #[arg(long, allow_negative_numbers = true)]
    yield_strength: Option<f64>,
    /// Coefficient of restitution.
    #[arg(long, allow_negative_numbers = true)]
    restitution: f64,
    /// Coefficient of static friction.
    #[arg(long, allow_negative_numbers = true)]
    friction: f64,
    /// Coefficient of rolling friction.
    #[arg(long, default_value_t = 0.0, allow_negative_numbers = true)]
    rolling_friction: f64,
    /// Speed of each moving body (m/s).
    #[arg(long, allow_negative_numbers = true)]
    speed: f64,
    /// Incidence angle from the surface normal (degrees).
    #[arg(long, default_value_t = 0.0, allow_negative_numbers = true)]
    angle_deg: f64,
    /// Initial spin about the axis normal to the plane of incidence (rad/s).
    #[arg(long, default_value_t = 0.0, allow_negative_numbers = true)]
    spin: f64,
    /// Time step (s); default: the law's critical time step / 200. A step above the critical
    /// one, or one that resolves the contact in fewer than 20 steps, is refused.
    #[arg(long, allow_negative_numbers = true)]
    dt: Option<f64>,
    /// HSCM's damping factor, a fraction of critical damping in [0, 1) (EDEM's default 0.05);
    /// 0 leaves only the hysteresis, whose rebound is the restitution given.
    #[arg(long, allow_negative_numbers = true)]
    damping: Option<f64>,
    /// Print the results as one JSON object.
    #[arg(long)]
    json: bool,
}

struct Simulate<'a>(&'a ImpactSetup);

impl LawVisitor for Simulate<'_> {
    type Output = Result<(ImpactReport, String), dem_contact::impact::ImpactError>;
    fn visit<L: ContactLaw + 'static>(self, law: L) -> Self::Output {
        simulate_impact(&law, self.0).map(|report| (report, law.name().to_owned()))
    }
}

/// What one impact gave: the report, the law's name, the spec it was dispatched from.
struct Outcome {
    report: ImpactReport,
    law_name: String,
    spec: LawSpec,
    rolling: RollingSpec,
    cohesion: CohesionSpec,
    material: Material,
}

/// Simulates the impact the arguments describe.
fn simulate(args: &Args) -> anyhow::Result<Outcome> {
    let rolling = match &args.rolling {
        Some(name) => name.parse::<RollingSpec>().context("--rolling")?,
        None => RollingSpec::None,
    };
    let cohesion = if args.cohesion.is_some() { CohesionSpec::Linear } else { CohesionSpec::None };
    let mut spec = LawSpec::new(args.law.clone()).with_rolling(rolling).with_cohesion(cohesion);
    if let Some(damping) = args.damping {
        if args.law != "hscm" {
            anyhow::bail!(
                "--damping is HSCM's damping factor; the {} law takes its damping from the \
                 restitution",
                args.law
            );
        }
        spec.damping_factor = damping;
    }
    let material = Material {
        density: args.density,
        youngs_modulus: args.youngs,
        poisson_ratio: args.poisson,
        yield_strength: args.yield_strength,
    };
    let partner = if args.wall {
        PartnerSetup::Wall { material: Material::rigid() }
    } else {
        PartnerSetup::Sphere { radius: args.radius2.unwrap_or(args.radius), material }
    };
    let setup = ImpactSetup {
        radius: args.radius,
        material,
        partner,
        coefficients: PairCoefficients {
            restitution: args.restitution,
            friction: args.friction,
            rolling_friction: args.rolling_friction,
            cohesion_energy_density: args.cohesion.unwrap_or(0.0),
        },
        speed: args.speed,
        incidence_angle: args.angle_deg.to_radians(),
        spin: args.spin,
        dt: args.dt,
    };
    let (report, law_name) = spec
        .dispatch(Simulate(&setup))
        .context("choosing the contact law")?
        .context("simulating the impact")?;
    Ok(Outcome { report, law_name, spec, rolling, cohesion, material })
}

/// Runs one impact and prints its results.
pub fn run(args: Args) -> anyhow::Result<()> {
    let Outcome { report, law_name, spec, rolling, cohesion, material } = simulate(&args)?;
    let summary = &report.summary;
    if args.json {
        println!("{}", serde_json::to_string(summary)?);
        return Ok(());
    }
    println!(
        "law                     {law_name} (rolling {}, cohesion {})",
        rolling.name(),
        cohesion.name()
    );
    if args.law == "hscm" {
        println!("damping factor          {}", spec.damping_factor);
        let source = if args.yield_strength.is_some() { "given" } else { "estimate 0.003 E" };
        println!(
            "yield strength          {:.6e} Pa ({source})",
            material.yield_strength_or_estimate()
        );
    }
    println!("max overlap             {:.6e} m", summary.max_overlap_m);
    println!("max normal force        {:.6e} N", summary.max_normal_force_n);
    println!("contact time            {:.6e} s", summary.contact_time_s);
    println!("normal restitution      {:.6}", summary.normal_restitution);
    match summary.tangential_restitution {
        Some(value) => println!("tangential restitution  {value:.6}"),
        None => println!("tangential restitution  undefined (no initial tangential slip)"),
    }
    println!("rebound angle           {:.4} deg", summary.rebound_angle_deg);
    println!("rebound spin            {:.6} rad/s", summary.rebound_spin_rad_s);
    println!("time step               {:.6e} s ({} steps)", summary.dt_s, summary.steps);
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A 5 mm HSCM sphere of E = 5 MPa at 1 m/s: the study's kind of stalk.
    fn hscm(restitution: f64) -> Args {
        Args {
            law: "hscm".into(),
            rolling: None,
            cohesion: None,
            radius: 0.005,
            radius2: None,
            wall: false,
            density: 1000.0,
            youngs: 5e6,
            poisson: 0.3,
            yield_strength: None,
            restitution,
            friction: 0.5,
            rolling_friction: 0.0,
            speed: 1.0,
            angle_deg: 0.0,
            spin: 0.0,
            dt: None,
            damping: None,
            json: false,
        }
    }

    fn restitution(args: &Args) -> f64 {
        simulate(args)
            .map(|o| o.report.summary.normal_restitution)
            .unwrap_or_else(|e| panic!("{e:#}"))
    }

    /// With `--damping 0` only HSCM's hysteresis dissipates, and its unloading stiffness is
    /// chosen so that the rebound is the restitution given. Tolerance 0.5 % of it: the
    /// integrator's first-order error at the default 200 steps per critical step (the contact
    /// lasts thousands of steps; the module docs of dem_contact::impact put such errors well
    /// below 1 %), far below the 14 % that EDEM's default damping 0.05 takes off (0.37 → 0.318).
    #[test]
    fn hscm_without_damping_returns_the_restitution_it_was_given() {
        for e in [0.12, 0.37, 0.8] {
            let undamped = restitution(&Args { damping: Some(0.0), ..hscm(e) });
            assert!((undamped - e).abs() <= 0.005 * e, "e = {e}: {undamped}");
            let damped = restitution(&hscm(e));
            assert!(damped < e * 0.95, "e = {e}: EDEM's damping 0.05 gave {damped}");
        }
    }

    #[test]
    fn damping_is_refused_for_other_laws_and_out_of_range() {
        let e = simulate(&Args { law: "hooke".into(), damping: Some(0.0), ..hscm(0.37) })
            .err()
            .map(|e| format!("{e:#}"))
            .unwrap_or_default();
        assert!(e.contains("--damping is HSCM's damping factor"), "{e}");
        let e = simulate(&Args { damping: Some(1.5), ..hscm(0.37) })
            .err()
            .map(|e| format!("{e:#}"))
            .unwrap_or_default();
        assert!(e.contains("damping_factor") && e.contains("[0, 1)"), "{e}");
    }

    /// `impact --dt 1e-3` once ran 2 steps and reported a restitution of 182: a step above the
    /// critical one is refused, and so is one that resolves the contact in fewer than 20 steps,
    /// each saying what to use.
    #[test]
    fn a_time_step_that_does_not_resolve_the_contact_is_refused() {
        // 1e-3 s is below this soft stalk's critical step, but the contact lasts 2 steps.
        let e = format!("{:#}", simulate(&Args { dt: Some(1e-3), ..hscm(0.37) }).err().unwrap());
        assert!(e.contains("at least 20 steps are needed") && e.contains("use at most"), "{e}");
        let e = format!("{:#}", simulate(&Args { dt: Some(1.0), ..hscm(0.37) }).err().unwrap());
        assert!(
            e.contains("exceeds the law's critical time step") && e.contains("use at most"),
            "{e}"
        );
        let contact = simulate(&hscm(0.37)).unwrap().report.summary.contact_time_s;
        let coarse = contact / 10.0;
        let e = format!("{:#}", simulate(&Args { dt: Some(coarse), ..hscm(0.37) }).err().unwrap());
        assert!(e.contains("at least 20 steps are needed") && e.contains("use at most"), "{e}");
        let fine = simulate(&Args { dt: Some(contact / 400.0), ..hscm(0.37) }).unwrap();
        assert!(fine.report.summary.steps > 20);
    }
}
