//! What a driver perceives of the platform's motion: the vestibular models (`vestibular`).

pub mod vestibular;
