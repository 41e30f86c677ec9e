//! serde support for the engine's `[T; D]` fields, which serde cannot derive for a generic D:
//! an array is written as a sequence, a vector of arrays as one flat sequence.

use serde::de::Error;
use serde::{Deserialize, Deserializer, Serialize, Serializer};

fn array_from<T: Copy, const D: usize, E: Error>(values: &[T]) -> Result<[T; D], E> {
    if values.len() != D {
        return Err(E::invalid_length(values.len(), &"one value per dimension"));
    }
    Ok(std::array::from_fn(|k| values[k]))
}

pub mod array {
    use super::*;

    pub fn serialize<S: Serializer, T: Serialize, const D: usize>(
        value: &[T; D],
        serializer: S,
    ) -> Result<S::Ok, S::Error> {
        value.as_slice().serialize(serializer)
    }

    pub fn deserialize<'de, De: Deserializer<'de>, T: Deserialize<'de> + Copy, const D: usize>(
        deserializer: De,
    ) -> Result<[T; D], De::Error> {
        array_from(&Vec::<T>::deserialize(deserializer)?)
    }
}

pub mod flat {
    use super::*;

    pub fn serialize<S: Serializer, T: Serialize, const D: usize>(
        values: &[[T; D]],
        serializer: S,
    ) -> Result<S::Ok, S::Error> {
        serializer.collect_seq(values.iter().flatten())
    }

    pub fn deserialize<'de, De: Deserializer<'de>, T: Deserialize<'de> + Copy, const D: usize>(
        deserializer: De,
    ) -> Result<Vec<[T; D]>, De::Error> {
        let flat = Vec::<T>::deserialize(deserializer)?;
        if D == 0 || flat.len() % D != 0 {
            return Err(De::Error::invalid_length(
                flat.len(),
                &"a multiple of the dimension",
            ));
        }
        flat.chunks_exact(D).map(array_from).collect()
    }
}
