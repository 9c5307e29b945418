//! A scene whose one obstacle is a mesh of arbitrary bytes at an arbitrary scale: mesh
//! parsing (OBJ or STL by the first byte), scaling, welding and parry's BVH build.
#![no_main]
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    if data.len() < 9 {
        return;
    }
    let scale = f64::from_le_bytes(data[1..9].try_into().expect("8 bytes"));
    let file = if data[0] & 1 == 0 { "m.obj" } else { "m.stl" };
    let text = format!(
        "name = \"fuzz\"\n[workspace]\nmin = [0, 0, 0]\nmax = [4, 4, 4]\n\
         [[obstacles]]\nname = \"m\"\nshape = {{ kind = \"mesh\", file = \"{file}\", scale = {scale:e} }}\n\
         pose = {{ position = [2, 2, 2] }}\n\
         [[objects]]\nname = \"o\"\nshape = {{ kind = \"sphere\", radius = 0.05 }}\n\
         start = {{ position = [0.2, 0.2, 0.2] }}\ngoal = {{ position = [3.8, 3.8, 3.8] }}\n"
    );
    let mesh = &data[9..];
    let _ = tandem_model::Scene::parse("fuzz.toml", &text, &mut |_| Ok(mesh.to_vec()));
});
