//! Every stylfab node kind, one file each in `kinds/`, and the one registry that lists them.
//!
//! Invariant: nothing here touches the file system, the cache or the clock. A node kind is a
//! pure function of its typed inputs and parameters (see [`api::NodeKind`]); the engine in
//! the `stylfab` crate reads files, hashes, caches and schedules.

pub mod api;
pub mod braille;
pub mod canny;
pub mod codec;
pub mod color;
pub mod cut_files;
mod geom;
pub mod matting;
pub mod ortho;
mod part_graph;
pub mod permutohedral;
pub mod raster;
pub mod sheet;
pub mod slice;
pub mod sparse;
pub mod superpixels;
mod tone;
pub mod trace;
pub mod wood;

mod kinds {
    pub mod baseline;
    pub mod blocks;
    pub mod braille_labels;
    pub mod cameras;
    pub mod color_map;
    pub mod composite;
    pub mod crf;
    pub mod details;
    pub mod dilate;
    pub mod edges;
    pub mod gaussian_blur;
    pub mod grayscale;
    pub mod joint_upsample;
    pub mod laser_export;
    pub mod layout;
    pub mod load_image;
    pub mod load_mesh;
    pub mod mesh_export;
    pub mod morphology;
    pub mod palette;
    pub mod parts;
    pub mod preview;
    pub mod print_plan;
    pub mod scribbles;
    pub mod sections;
    pub mod shading;
    pub mod skeleton;
    pub mod smoothness;
    pub mod study_analysis;
    pub mod study_schedule;
    pub mod tactile_check;
    pub mod threshold;
    pub mod water_map;
    pub mod woodblock_check;
}

use api::NodeKind;

/// All node kinds, sorted by name. Adding a kind: one file in `kinds/`, one line here, one
/// golden folder in `tests/golden/<kind>/`.
pub const ALL: &[NodeKind] = &[
    kinds::baseline::KIND,
    kinds::blocks::KIND,
    kinds::braille_labels::KIND,
    kinds::cameras::KIND,
    kinds::color_map::KIND,
    kinds::composite::KIND,
    kinds::crf::KIND,
    kinds::details::KIND,
    kinds::dilate::KIND,
    kinds::edges::KIND,
    kinds::gaussian_blur::KIND,
    kinds::grayscale::KIND,
    kinds::joint_upsample::KIND,
    kinds::laser_export::KIND,
    kinds::layout::KIND,
    kinds::load_image::KIND,
    kinds::load_mesh::KIND,
    kinds::mesh_export::KIND,
    kinds::morphology::KIND,
    kinds::palette::KIND,
    kinds::parts::KIND,
    kinds::preview::KIND,
    kinds::print_plan::KIND,
    kinds::scribbles::KIND,
    kinds::sections::KIND,
    kinds::shading::KIND,
    kinds::skeleton::KIND,
    kinds::smoothness::KIND,
    kinds::study_analysis::KIND,
    kinds::study_schedule::KIND,
    kinds::tactile_check::KIND,
    kinds::threshold::KIND,
    kinds::water_map::KIND,
    kinds::woodblock_check::KIND,
];

/// The node kind of that name.
pub fn find(name: &str) -> Option<&'static NodeKind> {
    ALL.iter().find(|k| k.name == name)
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::collections::HashSet;

    #[test]
    fn registry_is_sorted_and_unique() {
        let names: Vec<_> = ALL.iter().map(|k| k.name).collect();
        let mut sorted = names.clone();
        sorted.sort();
        sorted.dedup();
        assert_eq!(names, sorted, "registry must be sorted with no duplicates");
    }

    #[test]
    fn ports_and_params_have_distinct_names_and_docs() {
        for k in ALL {
            let mut seen = HashSet::new();
            for n in k
                .inputs
                .iter()
                .map(|p| p.name)
                .chain(k.params.iter().map(|p| p.name))
            {
                assert!(seen.insert(n), "{}: {n} is both a port and a parameter", k.name);
                assert!(n != "kind", "{}: 'kind' is reserved", k.name);
            }
            assert!(!k.outputs.is_empty(), "{} has no output", k.name);
            assert!(!k.doc.is_empty(), "{} has no doc", k.name);
            for p in k.params {
                assert!(!p.doc.is_empty(), "{}.{} has no doc", k.name, p.name);
            }
        }
    }

    #[test]
    fn painted_files_name_an_image_input_a_colour_table_and_a_colour() {
        use crate::api::{ParamType, PortType};
        let mut painted = 0;
        for k in ALL {
            for p in k.params {
                let ParamType::Painting { over, colors, blank } = p.ty else {
                    continue;
                };
                painted += 1;
                let what = format!("{}.{}", k.name, p.name);
                assert!(
                    k.input(over).is_some_and(|i| i.ty == PortType::Image),
                    "{what}: {over} is no image input"
                );
                assert!(
                    k.param(colors)
                        .is_some_and(|c| matches!(c.ty, ParamType::ColorTable)),
                    "{what}: {colors} is no colour table"
                );
                assert!(
                    k.param(blank).is_some_and(|c| matches!(c.ty, ParamType::Color)),
                    "{what}: {blank} is no colour"
                );
            }
        }
        assert!(painted > 0, "some kind has a painted file");
    }
}
