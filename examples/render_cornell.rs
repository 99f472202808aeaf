//! Renders the bundled Cornell box through the library API and prints what the
//! metering measured.
//!
//!     cargo run --release --example render_cornell -- cornell.png

use diffusor::{pipeline, scene::Scene, view};
use std::path::PathBuf;

fn main() -> Result<(), diffusor::Error> {
    let out = PathBuf::from(
        std::env::args()
            .nth(1)
            .unwrap_or_else(|| "cornell.png".into()),
    );
    let scene =
        Scene::load(&PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("scenes/cornell-box.ron"))?;
    let rendered = pipeline::render(&scene, |p| {
        if p.shots % 10 == 0 {
            eprintln!(
                "shot {:>4}: unshot {:.3} %",
                p.shots,
                100.0 * p.unshot_fraction
            );
        }
        true
    })?;
    let m = &rendered.metering;
    println!(
        "{} diffusors, median irradiance {:.4} W/m², m = {:.4}",
        m.diffusors.len(),
        m.median_irradiance,
        m.scale
    );
    view::write_png(&out, &rendered.image, &rendered.mapping)?;
    println!("wrote {}", out.display());
    Ok(())
}
