-- A capability's suggestion asks an atlas for its tightest robust turn of one sense, in any
-- bounds: one index a sense, so that it reads a few rows and not every entry's windows.
CREATE INDEX atlas_left_radius ON atlas_designs (atlas_id, left_radius_mm) WHERE left_radius_mm IS NOT NULL;
CREATE INDEX atlas_right_radius ON atlas_designs (atlas_id, right_radius_mm) WHERE right_radius_mm IS NOT NULL;
