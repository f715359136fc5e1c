# A foot transition model with long strides (the "dedicated foot transition model for making
# large steps" of Ch. VI §6.7.1): forward offsets up to 0.72 m in the standing foot's frame.
# Usage: clamber plan experiment=ch6_dynamic env=wide_gap transition=large_steps
name: contact_projection
step_x: [-0.2, -0.1, 0.0, 0.1, 0.2, 0.3, 0.4, 0.55, 0.72]
step_y: [0.18, 0.24]
step_yaw_deg: [-20.0, 0.0, 20.0]
