//! Profiling aid: analyses the three public designs many times.
use origami_crawl::{Design, ModelOptions, analyze};
fn main() {
    let designs = [
        Design { b: 90.0, h: 130.0, theta1: 109.0, theta2: 79.0, theta3: 80.0, theta_v: 45.0, x_v: 45.0, y_v: 80.0 },
        Design { b: 90.0, h: 130.0, theta1: 110.0, theta2: 70.0, theta3: 70.0, theta_v: 90.0, x_v: 45.0, y_v: 50.0 },
        Design { b: 90.0, h: 135.0, theta1: 140.0, theta2: 100.0, theta3: 60.0, theta_v: 60.0, x_v: 27.0, y_v: 36.0 },
    ];
    let o = ModelOptions::default();
    let t = std::time::Instant::now();
    let mut n = 0;
    for _ in 0..3000 {
        for d in &designs {
            std::hint::black_box(analyze(d, &o).unwrap());
            n += 1;
        }
    }
    println!("{:.1} µs per analysis", t.elapsed().as_secs_f64() * 1e6 / n as f64);
}
