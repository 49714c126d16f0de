//! Where a mesh's filename points: `package://NAME/REST` through the scenario's `[packages]`
//! table, then each `ROS_PACKAGE_PATH` entry searched for a folder NAME (the entry itself, or a
//! folder below it, shallowest first, as ROS finds packages in a workspace); `file:///ABS` and
//! `file://REL`, and plain paths, as paths (a relative one relative to the URDF's folder).
//!
//! Nothing is read here, and nothing surprising is resolved: REST of a `package://` path must
//! stay inside the package's folder (no absolute path, no `..` above it), a package name is one
//! plain folder name, and other schemes (`http://`, `model://`) are refused.

use std::collections::BTreeMap;
use std::ffi::OsStr;
use std::path::{Component, Path, PathBuf};

/// How deep below a `ROS_PACKAGE_PATH` entry a package folder is looked for.
pub const MAX_PACKAGE_DEPTH: usize = 4;
/// Most folders looked at below one `ROS_PACKAGE_PATH` entry.
pub const MAX_PACKAGE_FOLDERS: usize = 10_000;

/// What mesh filenames are resolved against.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct MeshPaths {
    /// The folder of the URDF (relative and `file://` paths start here).
    pub urdf_dir: PathBuf,
    /// `[packages]`: a package's folder by name (already made absolute or relative to the
    /// working directory by the caller).
    pub packages: BTreeMap<String, PathBuf>,
    /// The entries of `ROS_PACKAGE_PATH`, in order (empty when it is unset).
    pub ros_package_path: Vec<PathBuf>,
}

impl MeshPaths {
    /// The entries of a `ROS_PACKAGE_PATH` value (`:`-separated; empty entries dropped).
    pub fn split_ros_package_path(value: &OsStr) -> Vec<PathBuf> {
        std::env::split_paths(value)
            .filter(|p| !p.as_os_str().is_empty())
            .collect()
    }

    /// The file `filename` (as a URDF writes it) names, or why it names none.
    pub fn resolve(&self, filename: &str) -> Result<PathBuf, String> {
        if let Some(rest) = filename.strip_prefix("package://") {
            return self.package(rest);
        }
        if let Some(rest) = filename.strip_prefix("file://") {
            if rest.is_empty() {
                return Err("a file:// path names no file".into());
            }
            return Ok(self.plain(rest));
        }
        if let Some((scheme, _)) = filename.split_once("://") {
            return Err(format!(
                "the rig reads package://, file:// and plain paths, not {scheme}://"
            ));
        }
        if filename.is_empty() {
            return Err("the filename is empty".into());
        }
        Ok(self.plain(filename))
    }

    fn plain(&self, path: &str) -> PathBuf {
        let p = Path::new(path);
        if p.is_absolute() {
            p.to_path_buf()
        } else {
            self.urdf_dir.join(p)
        }
    }

    fn package(&self, rest: &str) -> Result<PathBuf, String> {
        let (name, inner) = rest.split_once('/').unwrap_or((rest, ""));
        if name.is_empty() || name == "." || name == ".." || name.contains('\\') {
            return Err(format!("'{name}' is not a package name"));
        }
        let inner = inside(inner)?;
        let root = match self.packages.get(name) {
            Some(dir) => dir.clone(),
            None => self.search(name).ok_or_else(|| {
                let where_ = if self.ros_package_path.is_empty() {
                    "ROS_PACKAGE_PATH is unset or empty".to_string()
                } else {
                    format!(
                        "no folder '{name}' within {MAX_PACKAGE_DEPTH} levels of ROS_PACKAGE_PATH ({})",
                        join(&self.ros_package_path)
                    )
                };
                format!(
                    "package '{name}' is not in the scenario's [packages] and {where_}: add {name} = \"FOLDER\" to [packages]"
                )
            })?,
        };
        Ok(root.join(inner))
    }

    /// The first folder named `name` in the `ROS_PACKAGE_PATH` entries: each entry itself, then
    /// breadth first below it (folders in name order, hidden ones skipped), bounded.
    fn search(&self, name: &str) -> Option<PathBuf> {
        self.ros_package_path.iter().find_map(|entry| {
            if entry.file_name() == Some(OsStr::new(name)) && entry.is_dir() {
                return Some(entry.clone());
            }
            let mut level = vec![entry.clone()];
            let mut seen = 0usize;
            for _ in 0..MAX_PACKAGE_DEPTH {
                let mut next = Vec::new();
                for dir in &level {
                    let Ok(read) = std::fs::read_dir(dir) else {
                        continue;
                    };
                    let mut children: Vec<PathBuf> = read
                        .filter_map(|e| e.ok())
                        .filter(|e| e.file_type().is_ok_and(|t| t.is_dir()))
                        .map(|e| e.path())
                        .filter(|p| {
                            !p.file_name()
                                .is_some_and(|n| n.to_string_lossy().starts_with('.'))
                        })
                        .collect();
                    children.sort();
                    if let Some(hit) = children
                        .iter()
                        .find(|c| c.file_name() == Some(OsStr::new(name)))
                    {
                        return Some(hit.clone());
                    }
                    seen += children.len();
                    if seen > MAX_PACKAGE_FOLDERS {
                        return None;
                    }
                    next.extend(children);
                }
                level = next;
            }
            None
        })
    }
}

/// The path inside a package, checked to stay inside it.
fn inside(inner: &str) -> Result<PathBuf, String> {
    let mut out = PathBuf::new();
    let mut depth = 0usize;
    for c in Path::new(inner).components() {
        match c {
            Component::Normal(part) => {
                out.push(part);
                depth += 1;
            }
            Component::CurDir => {}
            Component::ParentDir if depth > 0 => {
                out.pop();
                depth -= 1;
            }
            Component::ParentDir | Component::RootDir | Component::Prefix(_) => {
                return Err(format!(
                    "the path inside the package, '{inner}', leaves the package's folder"
                ));
            }
        }
    }
    if depth == 0 {
        return Err("a package:// path names no file inside the package".into());
    }
    Ok(out)
}

fn join(paths: &[PathBuf]) -> String {
    let parts: Vec<String> = paths.iter().map(|p| p.display().to_string()).collect();
    parts.join(":")
}

#[cfg(test)]
mod tests {
    use super::*;

    fn paths() -> MeshPaths {
        MeshPaths {
            urdf_dir: PathBuf::from("/robots/urdf"),
            packages: BTreeMap::from([("desc".to_string(), PathBuf::from("/pkgs/desc"))]),
            ros_package_path: vec![],
        }
    }

    #[test]
    fn filenames_resolve_as_documented() {
        let p = paths();
        let ok = |f: &str| p.resolve(f).unwrap();
        assert_eq!(
            ok("package://desc/meshes/a.stl"),
            Path::new("/pkgs/desc/meshes/a.stl")
        );
        assert_eq!(
            ok("package://desc/x/../a.stl"),
            Path::new("/pkgs/desc/a.stl")
        );
        assert_eq!(ok("file:///abs/a.stl"), Path::new("/abs/a.stl"));
        assert_eq!(ok("file://m/a.stl"), Path::new("/robots/urdf/m/a.stl"));
        assert_eq!(
            ok("../meshes/a.stl"),
            Path::new("/robots/urdf/../meshes/a.stl")
        );
        assert_eq!(ok("/abs/a.stl"), Path::new("/abs/a.stl"));
    }

    #[test]
    fn surprising_filenames_are_refused() {
        let p = paths();
        let err = |f: &str| p.resolve(f).unwrap_err();
        assert_eq!(
            err("package://desc/../other/a.stl"),
            "the path inside the package, '../other/a.stl', leaves the package's folder"
        );
        assert_eq!(
            err("package://desc//etc/passwd"),
            "the path inside the package, '/etc/passwd', leaves the package's folder"
        );
        assert_eq!(
            err("package://desc/"),
            "a package:// path names no file inside the package"
        );
        assert_eq!(err("package://../a.stl"), "'..' is not a package name");
        assert_eq!(
            err("http://example.org/a.stl"),
            "the rig reads package://, file:// and plain paths, not http://"
        );
        assert_eq!(
            err("package://nope/a.stl"),
            "package 'nope' is not in the scenario's [packages] and ROS_PACKAGE_PATH is unset or empty: add nope = \"FOLDER\" to [packages]"
        );
    }
}
