//! The structure the URDF elements `urdf-rs` reads must have: the element nodes ([`Node`]), the
//! children each may or must have, the attributes each requires and the numbers they hold; and
//! the context (`link 'a', collision 2`) that the pre-check's messages name.

/// The URDF elements `urdf-rs` reads, by their place in the document.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum Node {
    Robot,
    Link,
    Joint,
    Inertial,
    Visual,
    Collision,
    Geometry,
    Shape,
    Origin,
    Mass,
    Inertia,
    Material,
    Color,
    Texture,
    Axis,
    Limit,
    Dynamics,
    LinkRef,
    Mimic,
    Calibration,
    SafetyController,
    /// An element `urdf-rs` ignores (extensions such as `<gazebo>`), and all inside it.
    Unknown,
}

/// Children a node may have at most once.
const UNIQUE_CHILDREN: &[(Node, &[&str])] = &[
    (Node::Link, &["inertial"]),
    (Node::Inertial, &["origin", "mass", "inertia"]),
    (Node::Visual, &["origin", "geometry", "material"]),
    (Node::Collision, &["origin", "geometry"]),
    (Node::Material, &["color", "texture"]),
    (
        Node::Joint,
        &[
            "origin",
            "parent",
            "child",
            "axis",
            "limit",
            "dynamics",
            "mimic",
            "calibration",
            "safety_controller",
        ],
    ),
];

/// Children a node must have.
const REQUIRED_CHILDREN: &[(Node, &[&str])] = &[
    (Node::Joint, &["parent", "child"]),
    (Node::Inertial, &["mass", "inertia"]),
    (Node::Visual, &["geometry"]),
    (Node::Collision, &["geometry"]),
];

const SHAPES: [&str; 5] = ["box", "cylinder", "capsule", "sphere", "mesh"];
pub(super) const JOINT_TYPES: [&str; 7] = [
    "revolute",
    "continuous",
    "prismatic",
    "fixed",
    "floating",
    "planar",
    "spherical",
];

/// The node of element `name` inside `parent`.
pub(super) fn child_node(parent: Node, name: &str) -> Node {
    use Node as N;
    match (parent, name) {
        (N::Robot, "link") => N::Link,
        (N::Robot, "joint") => N::Joint,
        (N::Robot, "material") | (N::Visual, "material") => N::Material,
        (N::Link, "inertial") => N::Inertial,
        (N::Link, "visual") => N::Visual,
        (N::Link, "collision") => N::Collision,
        (N::Inertial | N::Visual | N::Collision | N::Joint, "origin") => N::Origin,
        (N::Inertial, "mass") => N::Mass,
        (N::Inertial, "inertia") => N::Inertia,
        (N::Visual | N::Collision, "geometry") => N::Geometry,
        (N::Geometry, _) => N::Shape,
        (N::Material, "color") => N::Color,
        (N::Material, "texture") => N::Texture,
        (N::Joint, "parent" | "child") => N::LinkRef,
        (N::Joint, "axis") => N::Axis,
        (N::Joint, "limit") => N::Limit,
        (N::Joint, "dynamics") => N::Dynamics,
        (N::Joint, "mimic") => N::Mimic,
        (N::Joint, "calibration") => N::Calibration,
        (N::Joint, "safety_controller") => N::SafetyController,
        _ => N::Unknown,
    }
}

/// Required attributes of an element (`urdf-rs` has no default for them), and its numeric
/// attributes with their count of numbers.
pub(super) fn attribute_rules(
    node: Node,
    element: &str,
    version: (u32, u32),
) -> (&'static [&'static str], Vec<(&'static str, usize)>) {
    use Node as N;
    let one = |names: &[&'static str]| names.iter().map(|n| (*n, 1)).collect::<Vec<_>>();
    match (node, element) {
        (N::Link, _) => (&["name"], vec![]),
        (N::Joint, _) => (&["name", "type"], vec![]),
        (N::Material, _) => (&["name"], vec![]),
        (N::LinkRef, _) => (&["link"], vec![]),
        (N::Origin, _) => {
            let mut numbers = vec![("xyz", 3), ("rpy", 3)];
            if version >= (1, 1) {
                numbers.push(("quat_xyzw", 4));
            }
            (&[], numbers)
        }
        (N::Axis, _) => (&["xyz"], vec![("xyz", 3)]),
        (N::Mass, _) => (&["value"], vec![("value", 1)]),
        (N::Inertia, _) => {
            const SIX: [&str; 6] = ["ixx", "ixy", "ixz", "iyy", "iyz", "izz"];
            (&SIX, one(&SIX))
        }
        (N::Limit, _) => {
            let mut numbers = one(&["lower", "upper", "effort", "velocity"]);
            if version >= (1, 2) {
                // URDF 1.2 reads a velocity not given as "no limit".
                numbers.extend(one(&["acceleration", "deceleration", "jerk"]));
                (&[], numbers)
            } else {
                // Before 1.2, urdf-rs needs the velocity, whatever the joint's type.
                (&["velocity"], numbers)
            }
        }
        (N::Dynamics, _) => (&[], one(&["damping", "friction"])),
        (N::Mimic, _) => (&["joint"], one(&["multiplier", "offset"])),
        (N::Calibration, _) => (&[], one(&["rising", "falling"])),
        (N::SafetyController, _) => (
            &["k_velocity"],
            one(&[
                "soft_lower_limit",
                "soft_upper_limit",
                "k_position",
                "k_velocity",
            ]),
        ),
        (N::Color, _) => (&["rgba"], vec![("rgba", 4)]),
        (N::Texture, _) => (&["filename"], vec![]),
        (N::Shape, "box") => (&["size"], vec![("size", 3)]),
        (N::Shape, "cylinder" | "capsule") => (&["radius", "length"], one(&["radius", "length"])),
        (N::Shape, "sphere") => (&["radius"], one(&["radius"])),
        (N::Shape, "mesh") => (&["filename"], vec![("scale", 3)]),
        _ => (&[], vec![]),
    }
}

/// One open element during the XML check.
pub(super) struct Open {
    pub(super) node: Node,
    pub(super) name: String,
    pub(super) offset: usize,
    /// Names of the URDF children seen so far.
    pub(super) children: Vec<String>,
}

impl Open {
    /// What is wrong with a child element `<name>` (local name `local`, node `node`) here, if
    /// anything: a non-shape in `<geometry>`, a second shape, or a second of a unique child.
    pub(super) fn child_problem(&self, node: Node, name: &str, local: &str) -> Option<String> {
        if self.node == Node::Geometry && !SHAPES.contains(&local) {
            let home = match local {
                "origin" | "material" => {
                    ": move it out of <geometry>, beside it in its <visual> or <collision>"
                        .to_string()
                }
                _ => String::new(),
            };
            return Some(format!(
                "<{name}> is not a shape: <geometry> holds one of <{}>{home}",
                SHAPES.join(">, <")
            ));
        }
        // <robot>'s children need no count (and counting them would cost time quadratic in
        // the number of links).
        if node == Node::Unknown || self.node == Node::Robot {
            return None;
        }
        let unique = UNIQUE_CHILDREN
            .iter()
            .any(|(n, c)| *n == self.node && c.contains(&local));
        let seen = self.children.iter().any(|c| c == local);
        let twice = (seen && unique) || (self.node == Node::Geometry && !self.children.is_empty());
        twice.then(|| {
            if self.node == Node::Geometry {
                "a second shape in <geometry>".to_string()
            } else {
                format!(
                    "<{name}> given twice in <{}>: delete the one you do not mean (ROS's parser reads the first; the rig does not guess)",
                    self.name
                )
            }
        })
    }
}

/// `link 'a', collision 2` or `joint 'j'`, for messages.
pub(super) fn context(owner: &str, part: &str) -> String {
    match (owner.is_empty(), part.is_empty()) {
        (true, _) => "<robot>".to_string(),
        (false, true) => owner.to_string(),
        (false, false) => format!("{owner}, {part}"),
    }
}

/// Leaves the message context of a link, joint, material or part when its element closes.
pub(super) fn end_part(node: Node, owner: &mut String, part: &mut String) {
    match node {
        Node::Link | Node::Joint => {
            owner.clear();
            part.clear();
        }
        Node::Material if part.is_empty() => owner.clear(),
        Node::Visual | Node::Collision | Node::Inertial => part.clear(),
        _ => {}
    }
}

/// Checks the children an element must have, when it closes.
pub(super) fn close(open: &Open, owner: &str, part: &str) -> Result<(), String> {
    let here = context(owner, part);
    for (n, required) in REQUIRED_CHILDREN {
        if *n == open.node {
            for r in *required {
                if !open.children.iter().any(|c| c == r) {
                    return Err(format!("{here}: <{}> has no <{r}>", open.name));
                }
            }
        }
    }
    if open.node == Node::Geometry && open.children.is_empty() {
        return Err(format!(
            "{here}: <geometry> has no shape (one of <{}>)",
            SHAPES.join(">, <")
        ));
    }
    Ok(())
}

/// Text is allowed only inside elements `urdf-rs` ignores.
pub(super) fn text_error(
    stack: &[Open],
    owner: &str,
    part: &str,
    root_seen: bool,
) -> Result<(), String> {
    match stack.last() {
        None if root_seen => Err("text after the </robot> element".to_string()),
        None => Err("text before the <robot> element".to_string()),
        Some(open) if open.node != Node::Unknown => Err(format!(
            "{}: text inside <{}>, which holds only elements and attributes",
            context(owner, part),
            open.name
        )),
        Some(_) => Ok(()),
    }
}
