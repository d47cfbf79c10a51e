//! Reading the part graph (the `graph` output of a `parts` node) back from its JSON, for the
//! node kinds that take it as an input (`cameras`, `layout`).

use glam::DVec3;
use serde_json::Value as Json;

use crate::api::NodeError;

/// A part graph in the mesh's part order.
pub(crate) struct PartGraph {
    /// Per part, its centre c̄_j.
    pub centers: Vec<DVec3>,
    /// Per edge in the graph's order, the two parts' indices and their connection point a_ij
    /// (the indices are equal if the graph joins a part to itself).
    pub edges: Vec<(usize, usize, DVec3)>,
}

fn vec3(v: &Json, what: &str) -> Result<DVec3, NodeError> {
    crate::ortho::vec3_from_json(v, what).map_err(NodeError::new)
}

/// Reads `graph` for a mesh with `names.len()` parts, `index` giving a part name's position in
/// the mesh (`None` for a name the mesh does not have). Every part of the mesh must have a
/// centre; edges are optional.
pub(crate) fn read(
    graph: &Json,
    names: &[String],
    index: impl Fn(&str) -> Option<usize>,
) -> Result<PartGraph, NodeError> {
    let parts = graph
        .get("parts")
        .and_then(Json::as_array)
        .ok_or_else(|| NodeError::new("graph: no `parts` array (wire the `graph` output of a parts node)"))?;
    let mut centers = vec![None; names.len()];
    for p in parts {
        let name = p
            .get("name")
            .and_then(Json::as_str)
            .ok_or_else(|| NodeError::new("graph: a part has no `name`"))?;
        let i = index(name).ok_or_else(|| {
            NodeError::new(format!(
                "graph: part {name:?} is not a part of the mesh (is the graph from this mesh?)"
            ))
        })?;
        let c = p
            .get("center")
            .ok_or_else(|| NodeError::new(format!("graph: part {name:?} has no `center`")))?;
        centers[i] = Some(vec3(c, &format!("graph: the centre of part {name:?}"))?);
    }
    let centers = centers
        .into_iter()
        .zip(names)
        .map(|(c, n)| c.ok_or_else(|| NodeError::new(format!("graph: the mesh's part {n:?} is missing"))))
        .collect::<Result<Vec<_>, _>>()?;
    let mut edges = Vec::new();
    for (k, e) in graph
        .get("edges")
        .and_then(Json::as_array)
        .into_iter()
        .flatten()
        .enumerate()
    {
        let pair: Vec<&str> = e
            .get("parts")
            .and_then(Json::as_array)
            .map(|a| a.iter().filter_map(Json::as_str).collect())
            .unwrap_or_default();
        if pair.len() != 2 {
            return Err(NodeError::new(format!("graph: edge {k} does not name two parts")));
        }
        let mut ij = [0; 2];
        for (slot, name) in ij.iter_mut().zip(&pair) {
            *slot = index(name).ok_or_else(|| {
                NodeError::new(format!(
                    "graph: edge {k} names {name:?}, which is not a part of the mesh"
                ))
            })?;
        }
        let point = vec3(
            e.get("point").unwrap_or(&Json::Null),
            &format!("graph: the connection point of {} and {}", pair[0], pair[1]),
        )?;
        edges.push((ij[0], ij[1], point));
    }
    Ok(PartGraph { centers, edges })
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    fn names() -> Vec<String> {
        vec!["seat".into(), "leg".into()]
    }

    fn index(n: &str) -> Option<usize> {
        ["seat", "leg"].iter().position(|m| *m == n)
    }

    #[test]
    fn reads_centres_in_mesh_order_and_edges_in_graph_order() {
        let g = json!({
            "parts": [
                {"name": "leg", "center": [1.0, 2.0, 3.0]},
                {"name": "seat", "center": [0.0, 0.0, 5.0]},
            ],
            "edges": [{"parts": ["leg", "seat"], "point": [0.5, 0.5, 4.0]}],
        });
        let pg = read(&g, &names(), index).unwrap();
        assert_eq!(
            pg.centers,
            vec![DVec3::new(0.0, 0.0, 5.0), DVec3::new(1.0, 2.0, 3.0)]
        );
        assert_eq!(pg.edges, vec![(1, 0, DVec3::new(0.5, 0.5, 4.0))]);
    }

    #[test]
    fn errors_name_what_is_wrong() {
        let err = |g: Json| read(&g, &names(), index).err().unwrap().message;
        assert!(err(json!({})).contains("`parts`"));
        let seat = json!({"name": "seat", "center": [0, 0, 0]});
        assert!(err(json!({"parts": [seat]})).contains("\"leg\" is missing"));
        let leg = json!({"name": "leg", "center": [0, 0, 0]});
        let e = err(json!({"parts": [seat, leg], "edges": [{"parts": ["seat"]}]}));
        assert!(e.contains("edge 0 does not name two parts"), "{e}");
        let e = err(json!({"parts": [seat, leg], "edges": [{"parts": ["seat", "arm"]}]}));
        assert!(e.contains("\"arm\""), "{e}");
        let e = err(json!({"parts": [seat, leg], "edges": [{"parts": ["seat", "leg"], "point": [1, 2]}]}));
        assert!(e.contains("connection point of seat and leg"), "{e}");
    }
}
