//! The solution and the image are bit-identical whatever the thread count.

use crate::support;

use crate::support::bits;

#[test]
fn one_and_two_threads_give_identical_results() {
    let mut scene = support::cornell_at_solver_defaults();
    scene.element_size = 0.05;
    scene.camera.width = 96;
    scene.camera.height = 96;
    let (a, b) = (
        support::render_with_threads(&scene, 1),
        support::render_with_threads(&scene, 2),
    );
    assert_eq!(a.solution.stats.shots, b.solution.stats.shots);
    assert_eq!(a.solution.stats.rays, b.solution.stats.rays);
    assert_eq!(bits(&a.solution.irradiance), bits(&b.solution.irradiance));
    assert_eq!(bits(&a.image.pixels), bits(&b.image.pixels));
    assert_eq!(a.metering.scale.to_bits(), b.metering.scale.to_bits());
}
