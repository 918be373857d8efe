//! The obj shape reader on arbitrary input: an error or a valid polygon, never a panic.
#![no_main]

use bdh_core::polygon::Polygon;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    if let Ok(text) = std::str::from_utf8(data)
        && let Ok(p) = Polygon::from_obj_str(text)
    {
        assert!(p.vertices().len() >= 3 && p.area() > 0.0);
    }
});
