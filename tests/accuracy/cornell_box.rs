//! The bundled Cornell box: renders, looks like a Cornell box, and does not leak.

use crate::support::{cornell_at_solver_defaults, irradiance};
use diffusor::{color::luminance, pipeline};
use glam::Vec3;

#[test]
fn cornell_box_renders_plausibly_without_leaks() {
    let scene = cornell_at_solver_defaults();
    let r = pipeline::render(&scene, |_| true).unwrap();
    let (w, h) = (r.image.width as usize, r.image.height as usize);

    // No NaN anywhere: vertex values, pixels, m.
    assert!(r.solution.irradiance.iter().all(|e| e.is_finite()));
    assert!(r.image.pixels.iter().all(|p| p.is_finite()));
    assert!(r.metering.scale.is_finite() && r.metering.scale > 0.0);
    assert_eq!(
        r.metering.diffusors.len(),
        100,
        "every grid ray meets the box"
    );

    // Red wall on the image's left, green on its right, in the displayed image.
    let shown = |x: usize, y: usize| r.mapping.display(r.image.pixels[y * w + x]);
    let red = shown(w / 16, h / 2);
    let green = shown(w - w / 16, h / 2);
    println!("left wall {red}, right wall {green}");
    assert!(
        red.x > 2.0 * red.y && red.x > 2.0 * red.z,
        "left wall is red: {red}"
    );
    assert!(
        green.y > 1.5 * green.x && green.y > 1.5 * green.z,
        "right wall is green: {green}"
    );

    let e = |p: Vec3, n: Vec3| luminance(irradiance(&r.mesh, &r.solution, p * 0.001, n));
    // The ceiling right beside the light, lit only indirectly, is brighter than the
    // ceiling's own corners and than the floor's corner in the tall block's
    // shadow. (The floor's other corners see the light directly, at about
    // 0.27 W/m² of luminance-weighted direct irradiance alone by the point-source
    // estimate Le·A·cos²θ/r², and come out as bright as or brighter than the
    // ceiling there: see docs/accuracy.md.)
    let ceiling = e(Vec3::new(278.0, 548.8, 210.0), Vec3::NEG_Y);
    let ceiling_corners = [
        Vec3::new(540.0, 548.8, 15.0),
        Vec3::new(15.0, 548.8, 15.0),
        Vec3::new(540.0, 548.8, 545.0),
        Vec3::new(15.0, 548.8, 545.0),
    ]
    .map(|p| e(p, Vec3::NEG_Y));
    let floor_corners = [
        Vec3::new(540.0, 0.0, 15.0),
        Vec3::new(15.0, 0.0, 15.0),
        Vec3::new(540.0, 0.0, 545.0),
        Vec3::new(15.0, 0.0, 545.0),
    ]
    .map(|p| e(p, Vec3::Y));
    println!(
        "ceiling beside the light {ceiling}, ceiling corners {ceiling_corners:?}, floor corners {floor_corners:?}"
    );
    for c in ceiling_corners {
        assert!(
            ceiling > c,
            "ceiling beside the light {ceiling} vs ceiling corner {c}"
        );
    }
    assert!(
        ceiling > floor_corners[2],
        "vs the shadowed floor corner {}",
        floor_corners[2]
    );

    // Under each block the floor gets < 5 % of what the floor beside it gets.
    // Footprints (mm) from the Cornell data; "under" is the footprint's centre
    // region (more than one element inside its outline), "beside" the mean over a
    // ring 50 mm outside it.
    let blocks = [
        [(130.0, 65.0), (82.0, 225.0), (240.0, 272.0), (290.0, 114.0)],
        [
            (423.0, 247.0),
            (265.0, 296.0),
            (314.0, 456.0),
            (472.0, 406.0),
        ],
    ];
    for (b, outline) in blocks.iter().enumerate() {
        let c = outline
            .iter()
            .fold((0.0, 0.0), |a, p| (a.0 + p.0 / 4.0, a.1 + p.1 / 4.0));
        let under: f32 = outline
            .iter()
            .map(|&(x, z)| {
                // Halfway from the centre to each corner: well inside the outline.
                e(Vec3::new(0.5 * (c.0 + x), 0.0, 0.5 * (c.1 + z)), Vec3::Y)
            })
            .chain([e(Vec3::new(c.0, 0.0, c.1), Vec3::Y)])
            .fold(0.0, f32::max);
        let ring: Vec<f32> = (0..16)
            .filter_map(|k| {
                let a = k as f32 / 16.0 * std::f32::consts::TAU;
                let radius = outline
                    .iter()
                    .map(|p| ((p.0 - c.0).powi(2) + (p.1 - c.1).powi(2)).sqrt())
                    .fold(0.0, f32::max);
                let (x, z) = (
                    c.0 + (radius + 50.0) * a.cos(),
                    c.1 + (radius + 50.0) * a.sin(),
                );
                let inside_room = (10.0..540.0).contains(&x) && (10.0..550.0).contains(&z);
                let clear_of_other = blocks.iter().all(|o| {
                    let oc = o
                        .iter()
                        .fold((0.0, 0.0), |s, p| (s.0 + p.0 / 4.0, s.1 + p.1 / 4.0));
                    ((x - oc.0).powi(2) + (z - oc.1).powi(2)).sqrt() > 150.0
                });
                (inside_room && clear_of_other).then(|| e(Vec3::new(x, 0.0, z), Vec3::Y))
            })
            .collect();
        let beside = ring.iter().sum::<f32>() / ring.len() as f32;
        println!(
            "block {b}: under {under:.5}, beside {beside:.5} ({} ring points)",
            ring.len()
        );
        assert!(ring.len() >= 6);
        assert!(
            under < 0.05 * beside,
            "block {b}: under {under} vs beside {beside}"
        );
    }
}
