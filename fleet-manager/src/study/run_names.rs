//! Short names for the runs a comparison shows: each folder's own name, with as many of its
//! parent folders as it takes to tell it from the others (`a/run` and `b/run`), and "#2",
//! "#3" after a folder given more than once.

use std::path::{Component, Path, PathBuf};

/// A name per folder of `dirs`, in their order, no two alike.
pub fn unique(dirs: &[PathBuf]) -> Vec<String> {
    let parts: Vec<Vec<String>> = dirs.iter().map(|d| components(d)).collect();
    // How many trailing components each name uses.
    let mut depth = vec![1usize; dirs.len()];
    loop {
        let names: Vec<String> = (0..dirs.len()).map(|i| tail(&parts[i], depth[i])).collect();
        let mut grew = false;
        for i in 0..dirs.len() {
            // Only another folder: the same folder twice is numbered instead.
            let clash = (0..dirs.len()).any(|j| names[j] == names[i] && parts[j] != parts[i]);
            if clash && depth[i] < parts[i].len() {
                depth[i] += 1;
                grew = true;
            }
        }
        if !grew {
            return numbered(names);
        }
    }
}

/// The folder's path components, absolute where it can be made so (`.` and `..` resolved by
/// the file system), else as given.
fn components(dir: &Path) -> Vec<String> {
    let path = std::fs::canonicalize(dir).unwrap_or_else(|_| dir.to_path_buf());
    let names: Vec<String> = path
        .components()
        .filter_map(|c| match c {
            Component::Normal(s) => Some(s.to_string_lossy().into_owned()),
            _ => None,
        })
        .collect();
    if names.is_empty() {
        vec![path.display().to_string()]
    } else {
        names
    }
}

fn tail(parts: &[String], depth: usize) -> String {
    parts[parts.len().saturating_sub(depth)..].join("/")
}

/// Names still alike (the same folder twice) get "#2", "#3", … after the first.
fn numbered(names: Vec<String>) -> Vec<String> {
    let mut out: Vec<String> = Vec::with_capacity(names.len());
    for (i, name) in names.iter().enumerate() {
        let before = names[..i].iter().filter(|n| *n == name).count();
        let mut candidate = if before == 0 {
            name.clone()
        } else {
            format!("{name}#{}", before + 1)
        };
        while out.contains(&candidate) {
            candidate.push('\'');
        }
        out.push(candidate);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn names(dirs: &[&str]) -> Vec<String> {
        unique(&dirs.iter().map(PathBuf::from).collect::<Vec<_>>())
    }

    #[test]
    fn a_folders_own_name_when_it_is_enough() {
        assert_eq!(
            names(&["/nonexistent/runs/base", "/nonexistent/runs/k1-0.5"]),
            ["base", "k1-0.5"]
        );
        assert_eq!(names(&["/nonexistent/runs/base/"]), ["base"]);
    }

    #[test]
    fn parents_are_added_only_to_the_names_that_clash() {
        assert_eq!(
            names(&["/x/a/run", "/x/b/run", "/x/c/other"]),
            ["a/run", "b/run", "other"]
        );
        assert_eq!(
            names(&["/p/a/s/run", "/q/a/s/run"]),
            ["p/a/s/run", "q/a/s/run"]
        );
    }

    #[test]
    fn the_same_folder_twice_is_numbered() {
        assert_eq!(
            names(&["/x/run", "/x/run", "/x/run"]),
            ["run", "run#2", "run#3"]
        );
    }

    #[test]
    fn a_relative_folder_is_named_by_where_it_is() {
        let dir = std::env::temp_dir().join(format!("fleet-names-{}", std::process::id()));
        std::fs::create_dir_all(dir.join("base")).unwrap();
        let dot = dir.join("base").join(".");
        let n = unique(&[dot, dir.join("base").join("..").join("base")]);
        std::fs::remove_dir_all(&dir).unwrap();
        assert_eq!(n, ["base", "base#2"]);
    }
}
