//! Style weights: each character plays a point on the simplex over its model's styles, set
//! through the API, morphed smoothly by [`StyleEvent`]s, or given on the command line.
//!
//! **What is interpolated.** A character's frequency is the weighted mean of the styles'
//! `omega` (set on its oscillator, so cadence, frequency events and coupling act on top of
//! it). Its pose is the weighted sum of the styles' baked tables read at the character's
//! phase: the styles share their sources and are put in phase at training (phase 0 is the
//! same moment of the gait in every style), so this is exactly the interpolation of means and
//! weights, and of the delays (as phases) to first order in their differences, at the cost of
//! one table read per style instead of `channels x sources` reads (measured against the
//! exact interpolation of the delays as phases in the tests).
//!
//! **Contact points.** A pinned foot of a blend must stay where the blend's own angles put
//! it, and the forward kinematics `P` of a weighted sum of Euler angles is not the weighted
//! sum of the styles' points (they differ by up to 1.8 cm between two of the seven walk
//! styles). For a mix of two or three styles the runtime reads, besides each style's points,
//! one table per pair of styles baked at build time, `C_kl = P((a_k + a_l) / 2) - (P(a_k) +
//! P(a_l)) / 2`, and takes
//!
//! `P(sum_k w_k a_k) = sum_k w_k P(a_k) + 4 sum_{k<l} w_k w_l C_kl`,
//!
//! which is exact when `P` is quadratic in the angles and at every 50/50 blend, and leaves
//! the third-order terms: within 0.075 cm of the forward kinematics for every pair of the
//! seven walk styles at weights 0.1 to 0.9 and for three-style mixes (measured; the test asks
//! for 0.15 cm). Larger mixes (a morph
//! between two blends) and models with more than
//! [`MAX_PAIR_STYLES`](crate::model::MAX_PAIR_STYLES) styles walk the blended angles' legs
//! instead (`legfk`: exact, about 150 ns more per character). Ground speed and heading rate
//! are the weighted sums; which feet may support the body and the flight height come from
//! the style with the largest weight.
//!
//! A morph from one mix to another over `duration_secs` follows the smoothstep
//! `3 s^2 - 2 s^3` of the elapsed fraction `s`, so weights, frequency and pose change with
//! zero rate at both ends.

use crate::error::{RuntimeError, param};

/// Most styles one mix holds (a morph between two mixes reads up to twice as many).
pub const MAX_BLEND: usize = 4;

/// A point on the simplex over a model's styles: at most [`MAX_BLEND`] styles with positive
/// weights summing to 1.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StyleMix {
    styles: [u16; MAX_BLEND],
    weights: [f64; MAX_BLEND],
    len: u8,
}

impl StyleMix {
    /// One style, weight 1.
    pub fn pure(style: usize) -> StyleMix {
        let mut m = StyleMix {
            styles: [0; MAX_BLEND],
            weights: [0.0; MAX_BLEND],
            len: 1,
        };
        m.styles[0] = style.min(u16::MAX as usize) as u16;
        m.weights[0] = 1.0;
        m
    }

    /// Weights `(style, weight)`: finite, >= 0, not all zero, at most [`MAX_BLEND`] of them
    /// positive, each style once; they are normalised to sum to 1 (zeros dropped).
    pub fn new(weights: &[(usize, f64)]) -> Result<StyleMix, RuntimeError> {
        let mut m = StyleMix {
            styles: [0; MAX_BLEND],
            weights: [0.0; MAX_BLEND],
            len: 0,
        };
        let mut total = 0.0;
        for (q, &(k, w)) in weights.iter().enumerate() {
            if !(w.is_finite() && w >= 0.0) {
                return Err(param(
                    "style weights",
                    format!("weight {w} of style {k} must be finite and >= 0"),
                ));
            }
            if weights[..q].iter().any(|o| o.0 == k) {
                return Err(param("style weights", format!("style {k} is given twice")));
            }
            if k > u16::MAX as usize {
                return Err(param("style weights", format!("no style {k}")));
            }
            if w == 0.0 {
                continue;
            }
            if m.len as usize == MAX_BLEND {
                return Err(param(
                    "style weights",
                    format!("at most {MAX_BLEND} styles may be blended at once"),
                ));
            }
            m.styles[m.len as usize] = k as u16;
            m.weights[m.len as usize] = w;
            m.len += 1;
            total += w;
        }
        if m.len == 0 || total <= 0.0 {
            return Err(param("style weights", "at least one weight must be > 0"));
        }
        for w in &mut m.weights[..m.len as usize] {
            *w /= total;
        }
        Ok(m)
    }

    /// Parse `name=w,name=w` against a model's style names (`name` alone is weight 1).
    pub fn parse(text: &str, names: &[String]) -> Result<StyleMix, RuntimeError> {
        let mut pairs = Vec::new();
        for part in text.split(',').map(str::trim).filter(|p| !p.is_empty()) {
            let (name, w) = match part.split_once('=') {
                Some((n, w)) => {
                    let w: f64 = w.trim().parse().map_err(|_| {
                        param(
                            "style weights",
                            format!("`{part}`: the weight is not a number"),
                        )
                    })?;
                    (n.trim(), w)
                }
                None => (part, 1.0),
            };
            let Some(k) = names.iter().position(|n| n == name) else {
                return Err(param(
                    "style weights",
                    format!(
                        "no style `{name}`; the model's styles are {}",
                        names.join(", ")
                    ),
                ));
            };
            if !(w.is_finite() && w >= 0.0) {
                return Err(param(
                    "style weights",
                    format!("`{part}`: the weight of style `{name}` must be finite and >= 0"),
                ));
            }
            if pairs.iter().any(|p: &(usize, f64)| p.0 == k) {
                return Err(param(
                    "style weights",
                    format!("style `{name}` is given twice"),
                ));
            }
            pairs.push((k, w));
        }
        StyleMix::new(&pairs)
    }

    /// The styles and weights.
    pub fn iter(&self) -> impl Iterator<Item = (usize, f64)> + '_ {
        self.styles[..self.len as usize]
            .iter()
            .zip(&self.weights[..self.len as usize])
            .map(|(&k, &w)| (k as usize, w))
    }

    /// The weight of style `k` (0 when absent).
    pub fn weight_of(&self, k: usize) -> f64 {
        self.iter().find(|e| e.0 == k).map_or(0.0, |e| e.1)
    }

    /// The largest style index used.
    pub(crate) fn max_style(&self) -> usize {
        self.iter().map(|e| e.0).max().unwrap_or(0)
    }
}

/// A change of style weights at `time_secs`, reached over `duration_secs` (0: at once).
#[derive(Debug, Clone, PartialEq)]
pub struct StyleEvent {
    /// When the morph starts, seconds of simulation time.
    pub time_secs: f64,
    /// The character, or `None` for every character.
    pub character: Option<usize>,
    /// The weights it ends at.
    pub mix: StyleMix,
    /// How long the morph takes, seconds (>= 0).
    pub duration_secs: f64,
}

/// A character's style: the morph it is in (or has finished).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct StyleState {
    pub from: StyleMix,
    pub to: StyleMix,
    pub start_secs: f64,
    pub duration_secs: f64,
}

/// Entries of an effective mix (a morph between two mixes).
pub(crate) const MAX_EFFECTIVE: usize = 2 * MAX_BLEND;

impl StyleState {
    pub fn pure(style: usize) -> StyleState {
        StyleState {
            from: StyleMix::pure(style),
            to: StyleMix::pure(style),
            start_secs: 0.0,
            duration_secs: 0.0,
        }
    }

    /// Whether the morph is over at `t`.
    #[inline]
    pub fn settled(&self, t: f64) -> bool {
        self.duration_secs <= 0.0 || t >= self.start_secs + self.duration_secs
    }

    /// The weights at time `t` into `out`; returns how many.
    #[inline]
    pub fn effective(&self, t: f64, out: &mut [(usize, f64); MAX_EFFECTIVE]) -> usize {
        if self.settled(t) {
            let mut n = 0;
            for e in self.to.iter() {
                out[n] = e;
                n += 1;
            }
            return n;
        }
        let x = ((t - self.start_secs) / self.duration_secs).clamp(0.0, 1.0);
        let s = x * x * (3.0 - 2.0 * x);
        let mut n = 0;
        for (k, w) in self.from.iter() {
            out[n] = (k, (1.0 - s) * w);
            n += 1;
        }
        for (k, w) in self.to.iter() {
            match out[..n].iter_mut().find(|e| e.0 == k) {
                Some(e) => e.1 += s * w,
                None => {
                    out[n] = (k, s * w);
                    n += 1;
                }
            }
        }
        n
    }

    /// The weights at `t` as a mix (the [`MAX_BLEND`] largest, renormalised): where a new
    /// morph starts from.
    pub fn mix_at(&self, t: f64) -> StyleMix {
        let mut e = [(0usize, 0.0f64); MAX_EFFECTIVE];
        let n = self.effective(t, &mut e);
        // In place, no allocation (a viewer reads this every frame for every character).
        e[..n].sort_unstable_by(|a, b| b.1.total_cmp(&a.1));
        StyleMix::new(&e[..n.min(MAX_BLEND)]).unwrap_or(self.to)
    }
}

/// An events-file line's time word: seconds, finite and >= 0 (else the message).
pub(crate) fn event_time(word: &str) -> Result<f64, String> {
    word.parse()
        .ok()
        .filter(|t: &f64| t.is_finite() && *t >= 0.0)
        .ok_or_else(|| format!("`{word}` is not a time in seconds"))
}

/// An events-file line's character word: an index below `characters`, or `all` (`None`).
pub(crate) fn event_character(word: &str, characters: usize) -> Result<Option<usize>, String> {
    if word == "all" {
        return Ok(None);
    }
    let i: usize = word
        .parse()
        .map_err(|_| format!("`{word}` is not a character index or `all`"))?;
    if i >= characters {
        return Err(format!("character {i} of {characters}"));
    }
    Ok(Some(i))
}

/// How long a gait switch of an events file's short form (`at 8.0 all run`) takes unless
/// the line says `over SECS`: about one walking cycle, so cadence, stride and the contact
/// timing pass through the values in between (a switch at once would jump).
pub const GAIT_SWITCH_SECS: f64 = 1.0;

/// Whether the words of an events line (its `#` comment gone) are a style line: `TIME style
/// ...`, or the short form `[at] TIME [character] I|all NAME [over SECS]` with `NAME` one of
/// `names` (a gait or style of the model).
fn style_line<'a>(words: &[&'a str], names: &[String]) -> Option<(bool, Vec<&'a str>)> {
    if words.get(1) == Some(&"style") {
        return Some((false, words.to_vec()));
    }
    let mut w = words.to_vec();
    if w.first() == Some(&"at") {
        w.remove(0);
    }
    if w.get(1) == Some(&"character") {
        w.remove(1);
    }
    let who = w.get(1)?;
    let name = w.get(2)?;
    let is_who = *who == "all" || who.parse::<usize>().is_ok();
    (is_who && names.iter().any(|n| n == name)).then_some((true, w))
}

/// Parse the style lines of an events file: `TIME style I|all NAME=W[,NAME=W...] [over SECS]`
/// (default over 0), or the short form `[at] TIME [character] I|all NAME [over SECS]` that
/// switches to one style, for instance from a walk to a run (default over
/// [`GAIT_SWITCH_SECS`]). `#` starts a comment. Returns the style events and the text
/// without those lines (blank lines in their place, so the other events' line numbers stay),
/// for [`parse_events`](crate::parse_events).
pub fn parse_style_events(
    text: &str,
    characters: usize,
    names: &[String],
) -> Result<(Vec<StyleEvent>, String), RuntimeError> {
    let mut events = Vec::new();
    let mut rest = String::with_capacity(text.len());
    for (ln, line) in text.lines().enumerate() {
        let body = line.split('#').next().unwrap_or("");
        let all: Vec<&str> = body.split_whitespace().collect();
        let Some((short, words)) = style_line(&all, names) else {
            rest.push_str(line);
            rest.push('\n');
            continue;
        };
        rest.push('\n');
        let at = |m: String| param("events", format!("line {}: {m}", ln + 1));
        let time_secs = event_time(words[0]).map_err(at)?;
        // Short form: TIME WHO NAME ...; long form: TIME style WHO WEIGHTS ...
        let first = if short { 1 } else { 2 };
        let character = match words.get(first) {
            Some(w) => event_character(w, characters).map_err(at)?,
            None => return Err(at("style needs a character (index or `all`)".into())),
        };
        let Some(spec) = words.get(first + 1) else {
            return Err(at("style needs weights, NAME=W[,NAME=W]".into()));
        };
        let mix = StyleMix::parse(spec, names).map_err(|e| at(e.to_string()))?;
        let default = if short { GAIT_SWITCH_SECS } else { 0.0 };
        let duration_secs = match (words.get(first + 2), words.get(first + 3)) {
            (None, _) => default,
            (Some(&"over"), Some(s)) => s
                .parse()
                .ok()
                .filter(|d: &f64| d.is_finite() && *d >= 0.0)
                .ok_or_else(|| at(format!("`{s}` is not a duration in seconds")))?,
            _ => return Err(at("expected `over SECS` after the weights".into())),
        };
        if let Some(extra) = words.get(first + 4) {
            return Err(at(format!("unexpected `{extra}`")));
        }
        events.push(StyleEvent {
            time_secs,
            character,
            mix,
            duration_secs,
        });
    }
    Ok((events, rest))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mixes_normalise_and_refuse_bad_weights() {
        let m = StyleMix::new(&[(2, 3.0), (0, 1.0), (5, 0.0)]).unwrap();
        assert_eq!(m.iter().count(), 2);
        assert!((m.weight_of(2) - 0.75).abs() < 1e-15 && m.weight_of(5) == 0.0);
        // Each refusal names the weights and says what is wrong with them.
        let refused = |w: &[(usize, f64)], why: &str| {
            let e = StyleMix::new(w).unwrap_err().to_string();
            assert!(
                e.starts_with("invalid style weights: ") && e.contains(why),
                "{e}"
            );
        };
        refused(
            &[(0, f64::NAN)],
            "weight NaN of style 0 must be finite and >= 0",
        );
        refused(&[(0, -1.0)], "weight -1 of style 0 must be finite and >= 0");
        refused(&[(0, 0.0)], "at least one weight must be > 0");
        refused(&[(0, 1.0), (0, 1.0)], "style 0 is given twice");
        // Parsed from names, errors name the style.
        let names = vec!["normal".to_string(), "elderly".to_string()];
        let e = StyleMix::parse("elderly=-1", &names)
            .unwrap_err()
            .to_string();
        assert!(e.contains("style `elderly`"), "{e}");
        let e = StyleMix::parse("normal=1,normal=2", &names)
            .unwrap_err()
            .to_string();
        assert!(e.contains("style `normal` is given twice"), "{e}");
        refused(
            &[(0, 1.0), (1, 1.0), (2, 1.0), (3, 1.0), (4, 1.0)],
            "at most 4 styles may be blended at once",
        );
        let names: Vec<String> = ["normal", "elderly"]
            .iter()
            .map(|s| s.to_string())
            .collect();
        let m = StyleMix::parse("elderly=0.7, normal=0.3", &names).unwrap();
        assert!((m.weight_of(1) - 0.7).abs() < 1e-15);
        let e = StyleMix::parse("happy=1", &names).unwrap_err();
        assert!(e.to_string().contains("normal, elderly"), "{e}");
    }

    #[test]
    fn a_morph_is_smooth_and_ends_at_its_target() {
        let st = StyleState {
            from: StyleMix::pure(0),
            to: StyleMix::pure(1),
            start_secs: 1.0,
            duration_secs: 2.0,
        };
        let mut e = [(0, 0.0); MAX_EFFECTIVE];
        let n = st.effective(2.0, &mut e);
        assert_eq!(n, 2);
        assert!((e[0].1 - 0.5).abs() < 1e-15 && (e[1].1 - 0.5).abs() < 1e-15);
        assert_eq!(st.effective(0.5, &mut e), 2);
        assert_eq!(e[0], (0, 1.0));
        assert_eq!(st.effective(3.0, &mut e), 1);
        assert_eq!(e[0], (1, 1.0));
        let m = st.mix_at(1.5);
        assert!((m.weight_of(0) + m.weight_of(1) - 1.0).abs() < 1e-12);
        assert!(m.weight_of(0) > m.weight_of(1));
    }

    #[test]
    fn style_lines_are_parsed_and_the_rest_kept() {
        let names: Vec<String> = ["normal", "exhausted"]
            .iter()
            .map(|s| s.to_string())
            .collect();
        let text =
            "1.0 coupling off\n2.0 style 3 exhausted=1 over 5 # morph\n3.0 style all normal\n";
        let (ev, rest) = parse_style_events(text, 4, &names).unwrap();
        assert_eq!(ev.len(), 2);
        assert_eq!(ev[0].character, Some(3));
        assert_eq!(ev[0].duration_secs, 5.0);
        assert_eq!(ev[1].character, None);
        assert_eq!(rest, "1.0 coupling off\n\n\n");
        // The short form switches to one style over a second, or as long as it says.
        let text = "at 8.0 all exhausted\n9 character 2 normal over 2\n4 play 0 wave\n";
        let (ev, rest) = parse_style_events(text, 4, &names).unwrap();
        assert_eq!(ev.len(), 2, "{ev:?}");
        assert_eq!((ev[0].time_secs, ev[0].character), (8.0, None));
        assert_eq!(ev[0].mix, StyleMix::pure(1));
        assert_eq!(ev[0].duration_secs, GAIT_SWITCH_SECS);
        assert_eq!((ev[1].character, ev[1].duration_secs), (Some(2), 2.0));
        assert_eq!(rest, "\n\n4 play 0 wave\n");
        for bad in [
            "1 style 9 normal",
            "1 style 0 happy",
            "x style 0 normal",
            "1 style 0 normal over -1",
            "1 style 0",
            "1 all normal over",
            "1 all normal over 1 more",
            "1 7 normal",
        ] {
            let e = parse_style_events(bad, 4, &names).unwrap_err();
            assert!(e.to_string().contains("line 1"), "{bad}: {e}");
        }
    }
}
