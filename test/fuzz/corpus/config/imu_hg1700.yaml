# Honeywell HG-1700 (tactical grade), Weaver (AFIT 2009) Table 4.1.
# Units are in the key names; prenav converts them to SI when it reads the file.
name: HG-1700
sample_interval_ms: 10.0
gyro_bias_sigma_deg_per_hr: 1.0
gyro_bias_time_constant_hr: 1.0
arw_deg_per_sqrt_hr: 0.3
gyro_scale_factor_sigma_ppm: 150
accel_bias_sigma_m_per_s2: 0.0098
accel_bias_time_constant_hr: 1.0
vrw_m_per_s_per_sqrt_hr: 0.57
accel_scale_factor_sigma_ppm: 300
