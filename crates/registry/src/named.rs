//! Choices named in the config and the log ([`crate::QuadrantRule`], [`crate::HeadingFrom`]):
//! the one of a name, or an error that lists the names.

/// The choice among `all` whose `name` is `wanted`; else "no `what` 'wanted' (one of …)".
pub(crate) fn parse<T: Copy>(
    all: &[T],
    name: fn(T) -> &'static str,
    wanted: &str,
    what: &str,
) -> Result<T, String> {
    all.iter()
        .copied()
        .find(|&c| name(c) == wanted)
        .ok_or_else(|| {
            let names: Vec<&str> = all.iter().map(|&c| name(c)).collect();
            format!("no {what} '{wanted}' (one of {})", names.join(", "))
        })
}
