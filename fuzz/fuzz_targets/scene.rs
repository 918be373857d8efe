//! The scene reader on arbitrary input, through the checks that run before the mesh (bounds,
//! polygon, cage): errors, never a panic.
#![no_main]

use bdh_core::scene::Scene;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    if let Ok(text) = std::str::from_utf8(data)
        && let Ok(scene) = Scene::from_json_str(text)
    {
        let _ = scene.bounds();
        if let Ok(p) = scene.polygon(std::path::Path::new("../assets/scenes")) {
            assert!(p.vertices().len() >= 3 && p.area() > 0.0);
            let _ = scene.cage(&p);
        }
    }
});
