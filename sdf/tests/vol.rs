//! Mitsuba `.vol` files: bit-exact round trips, and corrupt files refused whole.

mod common;
use common::*;
use isopath_sdf::*;

fn sample() -> VolGrid {
    let mut r = rng(30);
    let res = [5, 4, 3];
    // Awkward values on purpose: subnormals, negative zero, extremes.
    let mut data: Vec<f32> = (0..60).map(|_| r.range(-2.0, 2.0) as f32).collect();
    data[0] = -0.0;
    data[1] = f32::MIN_POSITIVE / 8.0;
    data[2] = f32::MAX;
    VolGrid { res, channels: 1, bbox: [-1.0, -0.5, 0.25, 1.0, 0.5, 2.0], data }
}

#[test]
fn round_trip_is_bit_exact() {
    let v = sample();
    let dir = std::env::temp_dir().join(format!("isopath-vol-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("a.vol");
    write_vol(&path, &v).unwrap();
    let bytes = std::fs::read(&path).unwrap();
    assert_eq!(&bytes[0..4], b"VOL\x03");
    assert_eq!(bytes.len(), 48 + 4 * 60);
    let back = read_vol(&path).unwrap();
    assert_eq!(back.res, v.res);
    assert_eq!(back.bbox.map(f32::to_bits), v.bbox.map(f32::to_bits));
    assert!(back.data.iter().zip(&v.data).all(|(a, b)| a.to_bits() == b.to_bits()));
    assert_eq!(back.to_bytes().unwrap(), bytes);
    // Through a GridSdf and back.
    let g = back.to_grid(Interp::Cubic).unwrap();
    assert_eq!(g.bounding_box().min, DVec3::new(-1.0, -0.5, 0.25));
    let again = VolGrid::from_grid(&g).unwrap();
    assert_eq!(again.to_bytes().unwrap(), bytes);
    // x fastest: value (i, j, k) at ((k·ny + j)·nx + i).
    assert_eq!(g.data()[g.flat_index(2, 1, 2)].to_bits(), v.data[(2 * 4 + 1) * 5 + 2].to_bits());
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn corrupt_files_are_refused() {
    let good = sample().to_bytes().unwrap();
    let mut cases: Vec<(&str, Vec<u8>)> = Vec::new();
    cases.push(("empty", vec![]));
    cases.push(("header only", good[..30].to_vec()));
    cases.push(("truncated by one byte", good[..good.len() - 1].to_vec()));
    let mut long = good.clone();
    long.push(0);
    cases.push(("one byte too long", long));
    let mut magic = good.clone();
    magic[0] = b'X';
    cases.push(("bad magic", magic));
    let mut ver = good.clone();
    ver[3] = 2;
    cases.push(("version 2", ver));
    let mut enc = good.clone();
    enc[4] = 3;
    cases.push(("encoding 3", enc));
    let mut zero = good.clone();
    zero[8..12].copy_from_slice(&0i32.to_le_bytes());
    cases.push(("zero resolution", zero));
    let mut neg = good.clone();
    neg[12..16].copy_from_slice(&(-4i32).to_le_bytes());
    cases.push(("negative resolution", neg));
    let mut huge = good.clone();
    for o in [8, 12, 16, 20] {
        huge[o..o + 4].copy_from_slice(&i32::MAX.to_le_bytes());
    }
    cases.push(("overflowing size", huge));
    let mut nan = good.clone();
    nan[48 + 4 * 7..48 + 4 * 8].copy_from_slice(&f32::NAN.to_le_bytes());
    cases.push(("NaN value", nan));
    let mut inf = good.clone();
    inf[48..52].copy_from_slice(&f32::INFINITY.to_le_bytes());
    cases.push(("infinite value", inf));
    for (name, bytes) in cases {
        let err = VolGrid::parse(&bytes).expect_err(name);
        let msg = err.to_string();
        assert!(msg.starts_with(".vol"), "{name}: {msg}");
        eprintln!("{name}: {msg}");
    }
    assert!(matches!(VolGrid::parse(&good[..good.len() - 1]), Err(VolError::WrongSize { .. })));
    let mut v = sample();
    v.channels = 3;
    v.data = vec![0.0; 180];
    assert!(matches!(v.to_grid(Interp::Cubic), Err(VolError::NotScalar(3))));
    assert!(read_vol("/nonexistent/x.vol").is_err());
}
