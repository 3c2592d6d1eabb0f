# WESS costs. Source of `unit` and `finance`: Allen (2022) dissertation Table 5.7
# and Eq. 5.1 (see docs/data-sources.md):
#   interest A_T = P((1+r)^q - 1) = $338,860; yearly capital (P + A_T)/q = $87,906;
#   maintenance (not financed) $28,921/yr; annual cost $116,827 per unit-year.
schema_version: 1
unit:
  capital_usd: 979738                 # Table 5.7, cost per unit
  maintenance_usd_per_year: 28921     # Table 5.7, not financed
finance:
  interest_rate: 0.02                 # Table 5.7 / Sec. 5.3.1
  life_years: 15                      # Table 5.7 (repayment period = life)
# Table 5.7 prints each column in whole dollars, truncated (338,860.35 -> 338,860;
# 87,906.56 -> 87,906), and Tables 5.10-5.12 use n x 116,827. "floor_usd" follows that
# convention for the per-unit annual cost; "none" keeps the exact 116,827.56.
rounding: floor_usd
# Per-kWh / per-kW model for sizing (network mode). ALL VALUES ARE ASSUMPTIONS:
# - capital_usd_per_kw: LIRR's 2.4 MW flywheel WESS pilot (West Hempstead) cost about $5.2 M
#   (Railway Gazette; docs/data-sources.md): 5.2e6 / 2400 = 2,167 $/kW, the whole cost attributed to the
#   power rating (flywheel stores hold only a few kWh per 500 kW unit).
# - capital_usd_per_kwh: no public split of the pilot cost was found; 10,000 $/kWh is an
#   assumed order of magnitude for a high-power store (flywheel / supercapacitor) in which
#   usable energy is the costly part. Change it for your technology.
# - capital_usd_per_site: 0 (assumption; site works are inside the per-kW figure).
# - maintenance_fraction_per_year: 28,921 / 979,738 = 0.0295 of capital per year (Table 5.7).
# Annualised like Table 5.7: capital x (1+r)^q / q + maintenance.
sizing:
  capital_usd_per_kwh: 10000
  capital_usd_per_kw: 2167
  capital_usd_per_site: 0
  maintenance_fraction_per_year: 0.0295
