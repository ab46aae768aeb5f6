#![allow(dead_code)]
use origami_crawl::geometry::Design;

pub fn design_i() -> Design {
    Design { b: 90.0, h: 130.0, theta1: 109.0, theta2: 79.0, theta3: 80.0, theta_v: 45.0, x_v: 45.0, y_v: 80.0 }
}
pub fn design_ii() -> Design {
    Design { b: 90.0, h: 130.0, theta1: 110.0, theta2: 70.0, theta3: 70.0, theta_v: 90.0, x_v: 45.0, y_v: 50.0 }
}
pub fn design_iii() -> Design {
    Design { b: 90.0, h: 135.0, theta1: 140.0, theta2: 100.0, theta3: 60.0, theta_v: 60.0, x_v: 27.0, y_v: 36.0 }
}
pub fn public_designs() -> [Design; 3] {
    [design_i(), design_ii(), design_iii()]
}
