//! The materials and particle templates of a scenario, built from their specs (with the
//! factory types' size distributions).

use dem_contact::Material;
use dem_geometry::distribution::{SieveClass, SieveDistribution};
use dem_geometry::{Clump, Sphere};
use nalgebra::Vector3;

use super::load::LoadedScenario;
use super::schema::{ShapeSpec, SizeSpec, TemplateSpec};
use crate::factory::{ParticleType, SizeDistribution};
use crate::{EngineError, ParticleTemplate};

impl LoadedScenario {
    pub(super) fn materials(&self) -> Result<Vec<(String, Material)>, EngineError> {
        self.scenario
            .materials
            .iter()
            .map(|m| {
                let material = match (m.youngs_modulus, m.shear_modulus) {
                    (Some(e), None) => Material {
                        density: m.density,
                        youngs_modulus: e,
                        poisson_ratio: m.poisson_ratio,
                        yield_strength: m.yield_strength,
                    },
                    (None, Some(g)) => Material {
                        yield_strength: m.yield_strength,
                        ..Material::from_shear_modulus(m.density, g, m.poisson_ratio)
                    },
                    _ => {
                        return Err(
                            self.error_at(&format!("\"{}\"", m.name), "give exactly one modulus")
                        );
                    }
                };
                Ok((m.name.clone(), material))
            })
            .collect()
    }

    fn spheres_of(&self, t: &TemplateSpec) -> Result<Vec<Sphere>, EngineError> {
        let geometry = |e: dem_geometry::GeometryError| {
            self.error_at(&format!("\"{}\"", t.name), format!("template `{}`: {e}", t.name))
        };
        match &t.shape {
            ShapeSpec::Sphere { radius } => {
                Ok(vec![Sphere { centre: Vector3::zeros(), radius: *radius }])
            }
            ShapeSpec::Straw { diameter, length, balls } => {
                let model =
                    dem_geometry::shapes::StrawModel::for_ball_count(*diameter, *length, *balls);
                dem_geometry::shapes::straw(*diameter, *length, model).map_err(geometry)
            }
            ShapeSpec::HollowStraw { diameter, length, skin, sphere_radius } => {
                dem_geometry::shapes::hollow_straw(*diameter, *length, *skin, *sphere_radius)
                    .map_err(geometry)
            }
            ShapeSpec::Film { width_x, width_y, nx, ny, sphere_radius } => {
                dem_geometry::shapes::film_sheet(*width_x, *width_y, *nx, *ny, *sphere_radius)
                    .map_err(geometry)
            }
            ShapeSpec::Csv { path } => {
                let full = self.base_dir.join(path);
                let text = std::fs::read_to_string(&full).map_err(|e| EngineError::Io {
                    path: full.display().to_string(),
                    message: e.to_string(),
                })?;
                dem_geometry::io::read_csv(&text, &full.display().to_string()).map_err(geometry)
            }
            ShapeSpec::Spheres(list) => Ok(list
                .iter()
                .map(|&(x, y, z, r)| Sphere { centre: Vector3::new(x, y, z), radius: r })
                .collect()),
        }
    }

    /// The templates with their size distributions (scale ranges set from the factory types).
    pub(super) fn templates(
        &self,
    ) -> Result<(Vec<ParticleTemplate>, Vec<ParticleType>), EngineError> {
        let s = &self.scenario;
        let mut templates = Vec::new();
        let mut clumps = Vec::new();
        for t in &s.templates {
            let material = self.material_index(&t.material, "template")?;
            let density = s.materials[material as usize].density;
            let spheres = self.spheres_of(t)?;
            let clump = match t.mass {
                Some(mass) => Clump::with_mass(spheres, mass),
                None => Clump::new(spheres, density),
            }
            .map_err(|e| {
                self.error_at(&format!("\"{}\"", t.name), format!("template `{}`: {e}", t.name))
            })?;
            templates.push(ParticleTemplate::from_clump(t.name.clone(), &clump, material)?);
            clumps.push(clump);
        }
        let mut types = Vec::new();
        let mut ranges: Vec<Option<(f64, f64)>> = vec![None; templates.len()];
        for ty in &s.factory.types {
            let k = self.template_index(&ty.template)?;
            let size = match &ty.size {
                SizeSpec::Fixed => SizeDistribution::Fixed,
                SizeSpec::Uniform { min, max } => {
                    SizeDistribution::UniformScale { min: *min, max: *max }
                }
                SizeSpec::Sieve(classes) => {
                    let distribution = SieveDistribution::new(
                        classes
                            .iter()
                            .map(|&(lower, upper, mass_fraction)| SieveClass {
                                lower,
                                upper,
                                mass_fraction,
                            })
                            .collect(),
                    )
                    .map_err(|e| {
                        self.error_at("Sieve", format!("factory type `{}`: {e}", ty.template))
                    })?;
                    SizeDistribution::Sieve { distribution, reference_size: clumps[k].sieve_size() }
                }
            };
            let (lo, hi) = size.scale_range();
            let range = ranges[k].map_or((lo, hi), |(a, b)| (a.min(lo), b.max(hi)));
            ranges[k] = Some(range);
            types.push(ParticleType { template: k, ratio: ty.ratio, size });
        }
        for (t, range) in templates.iter_mut().zip(ranges) {
            if let Some((lo, hi)) = range {
                *t = t
                    .clone()
                    .with_scale_range(lo, hi)
                    .map_err(|e| self.error_at("size", e.to_string()))?;
            }
        }
        Ok((templates, types))
    }
}
