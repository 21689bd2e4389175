//! The `.p` line grammar, with nom.

use nom::bytes::complete::{tag_no_case, take_till, take_while1};
use nom::character::complete::{space0, space1};
use nom::combinator::{opt, rest};
use nom::sequence::preceded;
use nom::{IResult, Parser};

use super::{RobotParams, SonarUnit};

/// Why a parameter file could not be read.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ParamsError {
    /// A value could not be read as the keyword's type.
    #[error("line {line}: {keyword} expects {expected}, got {value:?}")]
    BadValue {
        /// 1-based line number.
        line: usize,
        /// The keyword.
        keyword: String,
        /// What was expected.
        expected: &'static str,
        /// What was there.
        value: String,
    },
    /// A SonarUnit line without number, x, y and heading.
    #[error("line {line}: SonarUnit needs <number> <x> <y> <heading>, got {text:?}")]
    BadSonarUnit {
        /// 1-based line number.
        line: usize,
        /// The line.
        text: String,
    },
    /// A line that is not a section, a keyword line or a comment.
    #[error("line {line}: cannot read {text:?}")]
    Syntax {
        /// 1-based line number.
        line: usize,
        /// The line.
        text: String,
    },
}

/// One meaningful line.
#[derive(Debug, PartialEq)]
enum Line<'a> {
    Blank,
    Section(&'a str),
    Entry { keyword: &'a str, value: &'a str },
}

fn keyword(i: &str) -> IResult<&str, &str> {
    take_while1(|c: char| c.is_ascii_alphanumeric() || c == '_' || c == '.' || c == '-').parse(i)
}

fn line(i: &str) -> IResult<&str, Line<'_>> {
    // Everything after ';' is a comment.
    let (_, content) = take_till(|c| c == ';').parse(i)?;
    let content = content.trim();
    if content.is_empty() {
        return Ok(("", Line::Blank));
    }
    if let Ok((_, name)) = preceded(
        (
            tag_no_case::<_, _, nom::error::Error<&str>>("Section"),
            space1,
        ),
        rest,
    )
    .parse(content)
    {
        return Ok(("", Line::Section(name.trim())));
    }
    let (after, kw) = keyword(content)?;
    let (value, _) = opt(space1).parse(after)?;
    let (value, _) = space0(value)?;
    if !after.is_empty() && !after.starts_with(char::is_whitespace) {
        return Err(nom::Err::Error(nom::error::Error::new(
            after,
            nom::error::ErrorKind::Space,
        )));
    }
    Ok((
        "",
        Line::Entry {
            keyword: kw,
            value: value.trim(),
        },
    ))
}

pub(super) fn parse(text: &str) -> Result<RobotParams, ParamsError> {
    let mut base = RobotParams::builtin_p3dx();
    base.sonar.clear();
    base.class.clear();
    base.subclass.clear();
    parse_onto(base, text)
}

pub(super) fn parse_onto(mut p: RobotParams, text: &str) -> Result<RobotParams, ParamsError> {
    // A byte-order mark (Windows editors) is not part of line 1.
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    let mut sonar_seen = false;
    for (idx, raw) in text.lines().enumerate() {
        let n = idx + 1;
        let parsed = line(raw).map(|(_, l)| l).map_err(|_| ParamsError::Syntax {
            line: n,
            text: raw.to_string(),
        })?;
        let Line::Entry { keyword, value } = parsed else {
            continue;
        };
        let lower = keyword.to_ascii_lowercase();
        let num = |expected: &'static str| -> Result<f64, ParamsError> {
            value
                .split_whitespace()
                .next()
                .and_then(|v| v.parse::<f64>().ok())
                .filter(|v| v.is_finite())
                .ok_or_else(|| ParamsError::BadValue {
                    line: n,
                    keyword: keyword.to_string(),
                    expected,
                    value: value.to_string(),
                })
        };
        let boolean = || -> Result<bool, ParamsError> {
            match value.to_ascii_lowercase().as_str() {
                "true" | "1" => Ok(true),
                "false" | "0" => Ok(false),
                _ => Err(ParamsError::BadValue {
                    line: n,
                    keyword: keyword.to_string(),
                    expected: "true or false",
                    value: value.to_string(),
                }),
            }
        };
        let positive = || -> Result<f64, ParamsError> {
            let v = num("a positive number")?;
            if v > 0.0 {
                Ok(v)
            } else {
                Err(ParamsError::BadValue {
                    line: n,
                    keyword: keyword.to_string(),
                    expected: "a positive number",
                    value: value.to_string(),
                })
            }
        };
        let small = |expected| -> Result<u8, ParamsError> {
            let v = num(expected)?;
            if (0.0..=255.0).contains(&v) {
                Ok(v as u8)
            } else {
                Err(ParamsError::BadValue {
                    line: n,
                    keyword: keyword.to_string(),
                    expected,
                    value: value.to_string(),
                })
            }
        };
        match lower.as_str() {
            "class" => p.class = value.to_string(),
            "subclass" => p.subclass = value.to_ascii_lowercase(),
            "robotradius" => p.robot_radius = num("a length in mm")?,
            "robotdiagonal" => p.robot_diagonal = num("a length in mm")?,
            "robotwidth" => p.robot_width = num("a length in mm")?,
            "robotlength" => p.robot_length = num("a length in mm")?,
            "robotlengthfront" => p.robot_length_front = num("a length in mm")?,
            "robotlengthrear" => p.robot_length_rear = num("a length in mm")?,
            "holonomic" => p.holonomic = boolean()?,
            "maxrvelocity" => p.max_rot_vel = num("deg/s")?,
            "maxvelocity" => p.max_vel = num("mm/s")?,
            "maxlatvelocity" => p.max_lat_vel = num("mm/s")?,
            "hasmovecommand" => p.has_move_command = boolean()?,
            "requestiopackets" => p.request_io_packets = boolean()?,
            "requestencoderpackets" => p.request_encoder_packets = boolean()?,
            "switchtobaudrate" => {
                let v = num("a baud rate")?;
                p.switch_to_baud_rate = if (0.0..=4_000_000.0).contains(&v) {
                    v as u32
                } else {
                    return Err(ParamsError::BadValue {
                        line: n,
                        keyword: keyword.to_string(),
                        expected: "a baud rate",
                        value: value.to_string(),
                    });
                }
            }
            // A zero or negative factor turns every pose and range into nonsense (0 * ticks,
            // or a division by zero further on): refused.
            "angleconvfactor" => p.angle_conv_factor = positive()?,
            "distconvfactor" => p.dist_conv_factor = positive()?,
            "velconvfactor" => p.vel_conv_factor = positive()?,
            "rangeconvfactor" => p.range_conv_factor = positive()?,
            "diffconvfactor" => p.diff_conv_factor = positive()?,
            "vel2divisor" => p.vel2_divisor = positive()?,
            "gyroscaler" => p.gyro_scaler = num("a number")?,
            "frontbumpers" => p.front_bumpers = boolean()?,
            "numfrontbumpers" => p.num_front_bumpers = small("a segment count")?,
            "rearbumpers" => p.rear_bumpers = boolean()?,
            "numrearbumpers" => p.num_rear_bumpers = small("a segment count")?,
            "irnum" => p.ir_num = small("a count")?,
            "settablevelmaxes" => p.settable_vel_maxes = boolean()?,
            "settableaccsdecs" => p.settable_accs_decs = boolean()?,
            "transvelmax" => p.trans_vel_max = num("mm/s")?,
            "rotvelmax" => p.rot_vel_max = num("deg/s")?,
            "transaccel" => p.trans_accel = num("mm/s²")?,
            "transdecel" => p.trans_decel = num("mm/s²")?,
            "rotaccel" => p.rot_accel = num("deg/s²")?,
            "rotdecel" => p.rot_decel = num("deg/s²")?,
            "compasstype" => p.compass_type = value.to_string(),
            "sonarunit" => {
                if !sonar_seen {
                    // A file that lists sonar replaces the set it is laid over.
                    p.sonar.clear();
                    sonar_seen = true;
                }
                let unit = sonar_unit(value).ok_or_else(|| ParamsError::BadSonarUnit {
                    line: n,
                    text: raw.to_string(),
                })?;
                p.sonar.retain(|s| s.number != unit.number);
                p.sonar.push(unit);
            }
            _ => {
                p.extra.insert(lower, value.to_string());
            }
        }
    }
    p.sonar.sort_by_key(|s| s.number);
    Ok(p)
}

fn sonar_unit(value: &str) -> Option<SonarUnit> {
    let mut it = value.split_whitespace();
    let number = it.next()?.parse::<u8>().ok()?;
    let mut f = || it.next()?.parse::<f64>().ok().filter(|v| v.is_finite());
    Some(SonarUnit {
        number,
        x_mm: f()?,
        y_mm: f()?,
        heading_deg: f()?,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn line_kinds() {
        assert_eq!(line("").unwrap().1, Line::Blank);
        assert_eq!(line("  ; just a comment").unwrap().1, Line::Blank);
        assert_eq!(
            line("Section General settings").unwrap().1,
            Line::Section("General settings")
        );
        assert_eq!(
            line("RobotRadius 250   ; mm").unwrap().1,
            Line::Entry {
                keyword: "RobotRadius",
                value: "250"
            }
        );
        assert_eq!(
            line("CompassPort              ; empty value").unwrap().1,
            Line::Entry {
                keyword: "CompassPort",
                value: ""
            }
        );
        assert!(line("!!!").is_err());
    }
}
