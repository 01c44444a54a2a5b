# Honeywell H764-G (navigation grade), Weaver (AFIT 2009) Table 4.1.
# Units are in the key names; prenav converts them to SI when it reads the file.
name: H764-G
sample_interval_ms: 3.906
gyro_bias_sigma_deg_per_hr: 0.0015
gyro_bias_time_constant_hr: 1.0
arw_deg_per_sqrt_hr: 0.002
gyro_scale_factor_sigma_ppm: 5
accel_bias_sigma_m_per_s2: 2.45e-4
accel_bias_time_constant_hr: 1.0
vrw_m_per_s_per_sqrt_hr: 0.0143
accel_scale_factor_sigma_ppm: 100
