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
    /// Time step (s); default: the law's critical time step / 200.
    #[arg(long, allow_negative_numbers = true)]
    dt: Option<f64>,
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

/// Runs one impact and prints its results.
pub fn run(args: Args) -> anyhow::Result<()> {
    let rolling = match &args.rolling {
        Some(name) => name.parse::<RollingSpec>().context("--rolling")?,
        None => RollingSpec::None,
    };
    let cohesion = if args.cohesion.is_some() { CohesionSpec::Linear } else { CohesionSpec::None };
    let spec = LawSpec::new(args.law.clone()).with_rolling(rolling).with_cohesion(cohesion);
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
