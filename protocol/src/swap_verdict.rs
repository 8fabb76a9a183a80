//! The verdict of a `fleet swap`: the one word the manager's answer gives, carried as the
//! swap reply's `verdict: u32` ([`crate::wire::SwapReply`]); compared as this enum only.

/// How a swap request ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SwapVerdict {
    /// The new controller did not take over: the old one stays in charge.
    Failed,
    /// The new controller is in charge.
    InCharge,
    /// The request's settings were refused (bad input): nothing was started.
    Refused,
}

impl SwapVerdict {
    /// The value in the reply (0, 1, 2: the bytes of every earlier version).
    pub fn to_wire(self) -> u32 {
        match self {
            Self::Failed => 0,
            Self::InCharge => 1,
            Self::Refused => 2,
        }
    }

    /// The verdict a reply carries; `None` for a value no manager sends.
    pub fn from_wire(value: u32) -> Option<Self> {
        match value {
            0 => Some(Self::Failed),
            1 => Some(Self::InCharge),
            2 => Some(Self::Refused),
            _ => None,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn each_verdict_keeps_its_wire_value() {
        for (v, wire) in [
            (SwapVerdict::Failed, 0),
            (SwapVerdict::InCharge, 1),
            (SwapVerdict::Refused, 2),
        ] {
            assert_eq!(v.to_wire(), wire);
            assert_eq!(SwapVerdict::from_wire(wire), Some(v));
        }
        assert_eq!(SwapVerdict::from_wire(3), None);
    }
}
