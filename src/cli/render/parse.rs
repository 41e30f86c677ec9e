//! The value parsers of the render flags: times, colours, palettes, numbers, crops and slabs.

use crate::render::{ColorBy, Palette, Slab};

/// A time for `--at` and `--snapshots`: finite and ≥ 0.
pub fn parse_time(s: &str) -> Result<f64, String> {
    let t: f64 = s
        .trim()
        .parse()
        .map_err(|_| format!("'{s}' is not a number; give times like 0,100,1e4"))?;
    if t.is_finite() && t >= 0.0 {
        // -0 would be a second name for t = 0 ("t00000-0").
        Ok(t + 0.0)
    } else {
        Err(format!("{t} is not a time; times are finite and ≥ 0"))
    }
}

pub(super) fn parse_color_by(s: &str) -> Result<ColorBy, String> {
    match s.to_ascii_lowercase().as_str() {
        "mass" => Ok(ColorBy::Mass),
        "diameter" => Ok(ColorBy::Diameter),
        "speed" => Ok(ColorBy::Speed),
        "density" => Ok(ColorBy::Density),
        _ => Err("use mass, diameter, speed or density".into()),
    }
}

pub(super) fn parse_palette(s: &str) -> Result<Palette, String> {
    match s.to_ascii_lowercase().as_str() {
        "viridis" => Ok(Palette::Viridis),
        "inferno" => Ok(Palette::Inferno),
        "magma" => Ok(Palette::Magma),
        "plasma" => Ok(Palette::Plasma),
        "cividis" => Ok(Palette::Cividis),
        "turbo" => Ok(Palette::Turbo),
        _ => Err("use viridis, inferno, magma, plasma, cividis or turbo".into()),
    }
}

pub(super) fn parse_background(s: &str) -> Result<[u8; 3], String> {
    match s.to_ascii_lowercase().as_str() {
        "black" => return Ok([0, 0, 0]),
        "white" => return Ok([255, 255, 255]),
        _ => {}
    }
    let hex = s.strip_prefix('#').unwrap_or(s);
    let bad = || format!("'{s}' is not a colour; give rrggbb hex like 12121a, black or white");
    if hex.len() != 6 || !hex.is_ascii() {
        return Err(bad());
    }
    let byte = |k: usize| u8::from_str_radix(&hex[2 * k..2 * k + 2], 16).map_err(|_| bad());
    Ok([byte(0)?, byte(1)?, byte(2)?])
}

/// Comma-separated finite numbers, exactly `N` of them.
fn parse_numbers<const N: usize>(s: &str) -> Result<[f64; N], String> {
    let values: Vec<f64> = s
        .split(',')
        .map(|x| x.trim().parse::<f64>())
        .collect::<Result<_, _>>()
        .map_err(|_| format!("'{s}' is not {N} comma-separated numbers"))?;
    let values: [f64; N] = values
        .try_into()
        .map_err(|_| format!("'{s}' is not {N} comma-separated numbers"))?;
    if values.iter().all(|v| v.is_finite()) {
        Ok(values)
    } else {
        Err(format!("'{s}' holds a number that is not finite"))
    }
}

pub(super) fn parse_pair(s: &str) -> Result<(f64, f64), String> {
    parse_numbers::<2>(s).map(|[a, b]| (a, b))
}

pub(super) fn parse_crop(s: &str) -> Result<[f32; 4], String> {
    parse_numbers::<4>(s).map(|v| v.map(|x| x as f32))
}

pub(super) fn parse_slab(s: &str) -> Result<Slab, String> {
    let (axis, range) = s
        .split_once(',')
        .ok_or_else(|| format!("'{s}' is not AXIS,MIN,MAX, e.g. z,0,10"))?;
    let axis = match axis.trim().to_ascii_lowercase().as_str() {
        "x" | "0" => 0,
        "y" | "1" => 1,
        "z" | "2" => 2,
        _ => return Err(format!("'{axis}' is not an axis; use x, y or z")),
    };
    let [min, max] = parse_numbers::<2>(range)?;
    if min > max {
        return Err(format!("{min} > {max}; give MIN before MAX"));
    }
    Ok(Slab {
        axis,
        min: min as f32,
        max: max as f32,
    })
}
