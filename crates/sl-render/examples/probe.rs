//! Debug probe (not committed).
fn main() {
    let a: Vec<String> = std::env::args().collect();
    let f = sl_render::output::read_exr(std::path::Path::new(&a[1])).unwrap();
    let (x0, y0): (u32, u32) = (a[2].parse().unwrap(), a[3].parse().unwrap());
    for y in y0..y0 + 8 {
        let row: Vec<String> = (x0..x0 + 10).map(|x| format!("{:6.2}", f.get(x, y).x)).collect();
        println!("{y:3}: {}", row.join(" "));
    }
}
