//! Choosing a controller group by name: the one named, or the only one. The controller
//! (`--group`), `fleet swap --group`, the manager's swap server and `[[events]]` all choose
//! this way; each adds its own context to the error.

/// Why no group was chosen.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum GroupChoice {
    /// The name is none of the groups'.
    #[error("{name:?} is not one of the groups ({})", group_names(names))]
    Unknown { name: String, names: Vec<String> },
    /// No name, and not exactly one group.
    #[error("there are {} groups ({}): say which", names.len(), group_names(names))]
    Ambiguous { names: Vec<String> },
}

/// The index among `names` of the group `name` names, or without a name the only group's.
pub fn choose<S: AsRef<str>>(names: &[S], name: Option<&str>) -> Result<usize, GroupChoice> {
    let owned = || names.iter().map(|n| n.as_ref().to_owned()).collect();
    match name {
        Some(name) => names
            .iter()
            .position(|n| n.as_ref() == name)
            .ok_or_else(|| GroupChoice::Unknown {
                name: name.to_owned(),
                names: owned(),
            }),
        None if names.len() == 1 => Ok(0),
        None => Err(GroupChoice::Ambiguous { names: owned() }),
    }
}

/// Group names as messages list them: `baseline, brisk`.
pub fn group_names<S: AsRef<str>>(names: &[S]) -> String {
    names
        .iter()
        .map(|n| n.as_ref())
        .collect::<Vec<_>>()
        .join(", ")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_named_group_or_the_only_one() {
        let two = ["baseline", "brisk"];
        assert_eq!(choose(&two, Some("brisk")), Ok(1));
        assert_eq!(choose(&["fleet"], None), Ok(0));
        assert_eq!(choose(&["fleet"], Some("fleet")), Ok(0));
        let unknown = choose(&two, Some("nosuch")).unwrap_err();
        assert_eq!(
            unknown.to_string(),
            "\"nosuch\" is not one of the groups (baseline, brisk)"
        );
        assert!(matches!(
            choose(&two, None),
            Err(GroupChoice::Ambiguous { names }) if names == two
        ));
        let none: [&str; 0] = [];
        assert!(matches!(
            choose(&none, None),
            Err(GroupChoice::Ambiguous { .. })
        ));
        assert_eq!(group_names(&two), "baseline, brisk");
    }
}
