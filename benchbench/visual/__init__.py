"""Pictures every program draws: points on images, videos of frames, figures saved for papers."""
