-- κ_T in degrees at every interface, as MODEL.md gives every angle (issue 7).
ALTER TABLE designs RENAME COLUMN kappa_t_rad TO kappa_t_deg;
UPDATE designs SET kappa_t_deg = kappa_t_deg * 57.295779513082320876798154814105 WHERE kappa_t_deg IS NOT NULL;
