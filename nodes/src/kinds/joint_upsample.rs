//! `joint-upsample`: a label map made on the working raster carried to the print's finer
//! raster, its boundaries moved onto the edges of the finer photo (joint bilateral
//! upsampling, Kopf, Cohen, Lischinski and Uyttendaele 2007, for labels).
//!
//! The analysis (DenseCRF, smoothness, the water map) runs on the working raster
//! (`load-image`'s `image`); the blocks are built on the print raster (`load-image`'s
//! `print`), so their edges follow the photo's own, not the working raster's pixels. Each
//! print pixel `p` lies at `c(p)` on the working raster (pixel centres matched); every
//! working pixel `q` within `radius` of the working pixel nearest `c(p)` votes for its
//! label with the weight
//!
//! `exp(-|q - c(p)|² / 2 sigma_spatial²) * exp(-ΔE(guide(p), image(q))² / 2 sigma_range²)`
//!
//! (ΔE the CIE76 distance in CIE-Lab between the print pixel's colour and the working
//! pixel's), and `p` takes the label of the largest sum (ties: the lower label, unlabeled
//! last). So a print pixel takes the label of the nearby working pixels whose colour it
//! shares: a region boundary that the working raster blurred over a pixel falls where the
//! colour changes. Where every weight underflows (a colour far from all its neighbours'),
//! the label of the nearest working pixel is kept. A guide of the labels' own size returns
//! them unchanged, bit for bit (a photo that fits the working box). Every print pixel is
//! computed alone, in a fixed order, so the result does not depend on threads.

use ndarray::{Array2, Array3};
use rayon::prelude::*;

use crate::api::*;
use crate::color;

pub const KIND: NodeKind = NodeKind {
    name: "joint-upsample",
    version: 1,
    doc: "carry a label map to a finer raster of the same photo, boundaries on the finer photo's edges (joint bilateral upsampling)",
    inputs: &[
        PortSpec::new("labels", PortType::Labels, "the label map, on the image's raster"),
        PortSpec::new("image", PortType::Image, "the photo the labels were made on (load-image's image)"),
        PortSpec::new(
            "guide",
            PortType::Image,
            "the same photo at the finer raster (load-image's print)",
        ),
    ],
    outputs: &[PortSpec::new(
        "labels",
        PortType::Labels,
        "the labels on the guide's raster, same names and colours",
    )],
    params: &[
        ParamSpec {
            name: "radius",
            ty: ParamType::Int { min: 1, max: 5 },
            default: Default::Int(2),
            unit: "px",
            doc: "the votes come from the working pixels within this many of the nearest one (2: a 5 x 5 window)",
        },
        ParamSpec {
            name: "sigma_spatial",
            ty: ParamType::Float { min: 0.1, max: 10.0 },
            default: Default::Float(0.5),
            unit: "px",
            doc: "the spatial weight's standard deviation, in working pixels (Kopf et al.'s 0.5: a flat area keeps the working raster's shapes)",
        },
        ParamSpec {
            name: "sigma_range",
            ty: ParamType::Float { min: 0.5, max: 200.0 },
            default: Default::Float(8.0),
            unit: "ΔE",
            doc: "the colour weight's standard deviation, CIE76 ΔE between a print pixel and a working pixel",
        },
    ],
    run,
};

fn run(inputs: &Inputs, params: &Params, _ctx: &Context) -> Result<Outputs, NodeError> {
    let labels = inputs.labels("labels")?;
    let image = inputs.image("image")?;
    let guide = inputs.image("guide")?;
    let (h, w) = labels.labels.dim();
    if (image.height(), image.width()) != (h, w) {
        return Err(NodeError::new(format!(
            "the labels are {w} x {h} px but the image is {} x {} px; wire the photo they were made on",
            image.width(),
            image.height()
        )));
    }
    let (gh, gw) = (guide.height(), guide.width());
    let same_aspect = (gw as f64 * h as f64 - gh as f64 * w as f64).abs() <= (gw.max(gh) as f64);
    if gw < w || gh < h || !same_aspect {
        return Err(NodeError::new(format!(
            "the guide is {gw} x {gh} px, not the image ({w} x {h} px) at the same or a finer resolution"
        )));
    }
    let out = if (gh, gw) == (h, w) {
        labels.labels.clone()
    } else {
        let settings = Settings {
            radius: params.int("radius")? as usize,
            sigma_spatial: params.float("sigma_spatial")?,
            sigma_range: params.float("sigma_range")?,
        };
        upsample(&labels.labels, &color::image_lab(image), guide, &settings)
    };
    Ok(Outputs::from([(
        "labels",
        Value::Labels(LabelMap {
            labels: out,
            colors: labels.colors.clone(),
            names: labels.names.clone(),
        }),
    )]))
}

/// The weights' settings.
pub struct Settings {
    pub radius: usize,
    pub sigma_spatial: f64,
    pub sigma_range: f64,
}

/// Along one axis: for each of `fine` positions, the nearest of `coarse` positions and the
/// spatial weights of the `2 radius + 1` around it (0 outside the raster).
fn axis_taps(fine: usize, coarse: usize, s: &Settings) -> Vec<(usize, Vec<f64>)> {
    let scale = coarse as f64 / fine as f64;
    let r = s.radius as isize;
    (0..fine)
        .map(|i| {
            let c = ((i as f64 + 0.5) * scale - 0.5).clamp(0.0, (coarse - 1) as f64);
            let nearest = c.round() as usize;
            let weights = (-r..=r)
                .map(|d| {
                    let q = nearest as isize + d;
                    if q < 0 || q >= coarse as isize {
                        0.0
                    } else {
                        let dist = q as f64 - c;
                        (-dist * dist / (2.0 * s.sigma_spatial * s.sigma_spatial)).exp()
                    }
                })
                .collect();
            (nearest, weights)
        })
        .collect()
}

/// The labels carried to the guide's raster (`guide`'s size) by the weighted vote. A print
/// pixel whose window holds one label takes it without weighing (the vote could not differ),
/// so the colours are read only along boundaries.
pub fn upsample(labels: &Array2<u32>, lab: &Array3<f32>, guide: &Image, s: &Settings) -> Array2<u32> {
    let (h, w) = labels.dim();
    let (gh, gw) = (guide.height(), guide.width());
    let (xs, ys) = (axis_taps(gw, w, s), axis_taps(gh, h, s));
    let r = s.radius as isize;
    let range = 1.0 / (2.0 * s.sigma_range * s.sigma_range);
    let vote = |fy: usize, fx: usize| -> u32 {
        let (cy, wy) = &ys[fy];
        let (cx, wx) = &xs[fx];
        // the window's working pixels (those with a spatial weight)
        let window = || {
            (-r..=r)
                .zip(wy)
                .filter(|v| *v.1 != 0.0)
                .flat_map(move |(dy, &sy)| {
                    (-r..=r).zip(wx).filter(|v| *v.1 != 0.0).map(move |(dx, &sx)| {
                        let q = ((*cy as isize + dy) as usize, (*cx as isize + dx) as usize);
                        (q, sy * sx)
                    })
                })
        };
        let first = labels[[*cy, *cx]];
        if window().all(|(q, _)| labels[q] == first) {
            return first;
        }
        let g = color::srgb_to_lab([0, 1, 2].map(|k| f64::from(guide.rgb[[fy, fx, k]])));
        // (label, weight) of the window, in the order first met
        let mut votes: [(u32, f64); 121] = [(UNLABELED, 0.0); 121];
        let mut n = 0;
        for (q, spatial) in window() {
            let d2: f64 = (0..3)
                .map(|k| (g[k] - f64::from(lab[[q.0, q.1, k]])).powi(2))
                .sum();
            let weight = spatial * (-d2 * range).exp();
            let l = labels[q];
            match votes[..n].iter_mut().find(|v| v.0 == l) {
                Some(v) => v.1 += weight,
                None => {
                    votes[n] = (l, weight);
                    n += 1;
                }
            }
        }
        let best = votes[..n]
            .iter()
            .filter(|v| v.1 > 0.0)
            .max_by(|a, b| a.1.total_cmp(&b.1).then(b.0.cmp(&a.0)));
        best.map_or(first, |v| v.0)
    };
    let mut out = vec![UNLABELED; gh * gw];
    out.par_chunks_mut(gw.max(1)).enumerate().for_each(|(fy, row)| {
        for (fx, label) in row.iter_mut().enumerate() {
            *label = vote(fy, fx);
        }
    });
    Array2::from_shape_vec((gh, gw), out).expect("one label per pixel")
}

#[cfg(test)]
mod tests {
    use super::*;

    fn settings() -> Settings {
        Settings {
            radius: 2,
            sigma_spatial: 0.5,
            sigma_range: 8.0,
        }
    }

    /// The photo of per-pixel CIE-Lab colours `lab`.
    fn photo(lab: Array2<[f32; 3]>) -> Image {
        let (h, w) = lab.dim();
        Image {
            rgb: Array3::from_shape_fn((h, w, 3), |(y, x, c)| {
                color::lab_to_srgb(lab[[y, x]].map(f64::from))[c] as f32
            }),
            alpha: None,
        }
    }

    /// A photo `w` x `h` px, dark left of `edge` (in its own pixels, fractional) and light
    /// right of it, the edge pixel a mix of the two.
    fn step(w: usize, h: usize, edge: f64) -> Image {
        let (dark, light) = ([20f32, 0.0, 0.0], [80f32, 0.0, 0.0]);
        photo(Array2::from_shape_fn((h, w), |(_, x)| {
            let cover = (edge - x as f64).clamp(0.0, 1.0) as f32;
            [0, 1, 2].map(|k| cover * dark[k] + (1.0 - cover) * light[k])
        }))
    }

    #[test]
    fn boundaries_move_onto_the_finer_photos_edge() {
        // the coarse photo's edge runs through the middle of pixel 4 (at 4.5 of 10); its
        // labels put pixel 4 on the dark side; at 4x the edge is at print pixel 18
        let coarse = color::image_lab(&step(10, 6, 4.5));
        let labels = Array2::from_shape_fn((6, 10), |(_, x)| u32::from(x > 4));
        let fine = step(40, 24, 18.0);
        let out = upsample(&labels, &coarse, &fine, &settings());
        assert_eq!(out.dim(), (24, 40));
        for ((y, x), &l) in out.indexed_iter() {
            assert_eq!(l, u32::from(x >= 18), "print pixel ({x}, {y})");
        }
        // nearest-neighbour enlargement would put print pixels 18 and 19 on the dark side
        let xs = axis_taps(40, 10, &settings());
        assert_eq!(
            (
                labels[[0, xs[18].0]],
                labels[[0, xs[19].0]],
                labels[[0, xs[20].0]]
            ),
            (0, 0, 1)
        );
    }

    #[test]
    fn flat_colour_keeps_the_nearest_labels_shape() {
        // one colour everywhere: the spatial weight alone decides, and a 2 x 2 block of
        // label 1 in a field of 0 comes out where it was, enlarged
        let coarse = color::image_lab(&photo(Array2::from_elem((8, 8), [50f32, 0.0, 0.0])));
        let fine = photo(Array2::from_elem((24, 24), [50f32, 0.0, 0.0]));
        let labels = Array2::from_shape_fn((8, 8), |(y, x)| {
            u32::from((3..5).contains(&y) && (3..5).contains(&x))
        });
        let out = upsample(&labels, &coarse, &fine, &settings());
        let ones: usize = out.iter().filter(|&&l| l == 1).count();
        assert!((out[[12, 12]], out[[0, 0]], out[[23, 23]]) == (1, 0, 0));
        // the block's 36 print pixels, give or take its rim
        assert!((25..=49).contains(&ones), "{ones} print pixels of label 1");
    }

    #[test]
    fn a_guide_of_the_labels_size_returns_them_and_a_smaller_one_is_refused() {
        let rgb = |w, h| Image {
            rgb: Array3::from_shape_fn((h, w, 3), |(y, x, c)| ((x * 7 + y * 3 + c) % 10) as f32 / 10.0),
            alpha: None,
        };
        let labels = LabelMap {
            labels: Array2::from_shape_fn((6, 8), |(y, x)| ((x + y) % 3) as u32),
            colors: vec![[0, 0, 0], [128, 128, 128], [255, 255, 255]],
            names: vec!["a".into(), "b".into(), "c".into()],
        };
        let run_with = |guide: Image| {
            let inputs = Inputs::new(
                [
                    ("labels", Value::Labels(labels.clone())),
                    ("image", Value::Image(rgb(8, 6))),
                    ("guide", Value::Image(guide)),
                ]
                .into_iter()
                .map(|(k, v)| (k, std::sync::Arc::new(v)))
                .collect(),
            );
            (KIND.run)(&inputs, &KIND.params_with(&[]), &Context::default())
        };
        match run_with(rgb(8, 6)).unwrap().remove("labels") {
            Some(Value::Labels(l)) => assert_eq!(l, labels),
            other => panic!("{other:?}"),
        }
        match run_with(rgb(16, 12)).unwrap().remove("labels") {
            Some(Value::Labels(l)) => assert_eq!((l.labels.dim(), l.names), ((12, 16), labels.names.clone())),
            other => panic!("{other:?}"),
        }
        let err = run_with(rgb(4, 3)).unwrap_err().message;
        assert!(err.contains("the guide is 4 x 3 px"), "{err}");
        let err = run_with(rgb(16, 6)).unwrap_err().message;
        assert!(err.contains("not the image (8 x 6 px)"), "{err}");
    }

    #[test]
    fn the_result_does_not_depend_on_the_thread_count() {
        let coarse = color::image_lab(&photo(Array2::from_shape_fn((20, 30), |(y, x)| {
            [((x * 13 + y * 7) % 100) as f32, 0.0, 0.0]
        })));
        let fine = photo(Array2::from_shape_fn((60, 90), |(y, x)| {
            [((x / 3 * 13 + y / 3 * 7) % 100) as f32, 5.0, 0.0]
        }));
        let labels = Array2::from_shape_fn((20, 30), |(y, x)| ((x * 13 + y * 7) % 100 / 30) as u32);
        let one = rayon::ThreadPoolBuilder::new().num_threads(1).build().unwrap();
        let a = one.install(|| upsample(&labels, &coarse, &fine, &settings()));
        let b = upsample(&labels, &coarse, &fine, &settings());
        assert_eq!(a, b);
    }
}
