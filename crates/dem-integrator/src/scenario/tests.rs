//! Unit tests of the scenario module's private parts (the RON span scanner).

use super::ron_spans;

#[test]
fn fields_are_found_where_they_are_not_where_their_names_first_appear() {
    let text = r##"// rig: plate_material: "x" in a comment
#![enable(implicit_some)]
Scenario(
    name: "rig: (plate_material: \"x\")", /* rig: Box( /* nested */ ) */
    note: 'r', raw: r#"plate_material: "x""#,
    rig: Mesh(
        wall_material: "steel",
        meshes: [
            (path: "a, b.stl", role: Plate, material: "y"),
            (role: Other, path: "c.stl", material: "x"),
        ],
    ),
)"##;
    assert_eq!(
        ron_spans::body(text, (0, text.len())).map(|b| &text[b.0..b.1]),
        Some("enable(implicit_some)")
    );
    let root = ron_spans::struct_body(text, (0, text.len())).unwrap();
    let rig = ron_spans::field(text, root, "rig").unwrap();
    assert!(text[rig.0..rig.1].starts_with("Mesh(") && text[rig.0..rig.1].ends_with(')'));
    let rig = ron_spans::body(text, rig).unwrap();
    let wall = ron_spans::field(text, rig, "wall_material").unwrap();
    assert_eq!(&text[wall.0..wall.1], "\"steel\"");
    assert_eq!(ron_spans::field(text, rig, "material"), None);
    let list = ron_spans::body(text, ron_spans::field(text, rig, "meshes").unwrap()).unwrap();
    let parts = ron_spans::elements(text, list);
    assert_eq!(parts.len(), 2);
    let second = ron_spans::body(text, parts[1]).unwrap();
    let material = ron_spans::field(text, second, "material").unwrap();
    assert_eq!(&text[material.0..material.1], "\"x\"");
    let first = ron_spans::body(text, parts[0]).unwrap();
    let path = ron_spans::field(text, first, "path").unwrap();
    assert_eq!(&text[path.0..path.1], "\"a, b.stl\"");
}
