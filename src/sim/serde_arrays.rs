//! serde support for the engine's `[T; D]` fields, which serde cannot derive for a generic D:
//! an array is written as a sequence.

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
